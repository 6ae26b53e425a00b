"""tuilabel: a keyboard-driven terminal labeler for walkable paths in video."""

__version__ = "0.1.0"
