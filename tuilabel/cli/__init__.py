"""The ``tuilabel`` command: one group, a module per subcommand over the core.

Every subcommand reports bad input as one line on stderr (``tuilabel: error: ...``) and exits
with status 2; it never leaves a label file half-written, and never writes over an input.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..core.errors import TuilabelError
from . import adjudicate, batch, hints, imports, label, synth, track, turn
from .common import EXIT_BAD_INPUT, EXIT_INTERRUPTED, OneLineParser, Progress

__all__ = ["main", "build_parser", "Progress"]


def build_parser() -> OneLineParser:
    parser = OneLineParser(
        prog="tuilabel",
        description="Keyboard-driven terminal labeler for walkable paths in video.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"tuilabel {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    label.add_parser(sub)
    adjudicate.add_parser(sub)
    track.add_parser(sub)
    synth.add_parser(sub)
    batch.add_parsers(sub)
    imports.add_parser(sub)
    hints.add_parser(sub)
    turn.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, or a bad argument (already said in one line)
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return args.func(args)
    except TuilabelError as e:
        print(f"tuilabel: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("tuilabel: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return 0
    except OSError as e:  # a file we were told to write or read: say which, in one line
        where = f"{e.filename}: " if e.filename else ""
        print(f"tuilabel: error: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
