"""The trail-walk generator: rendered forest walks with known truth (``tuilabel synth``)."""

from .walk import TrailWalk, WalkSpec
from .writer import write_walk

__all__ = ["TrailWalk", "WalkSpec", "write_walk"]
