"""The pure core of tuilabel: frames, labels, tracking, geometry.

Nothing in this package imports textual; the TUI and the CLI are thin layers over it.
"""
