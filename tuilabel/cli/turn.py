"""``tuilabel turn``: a label file written on a rotated video's stored (sideways) frames,
turned upright as the video's frames are shown (see :mod:`tuilabel.core.turn`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import OutputError, TuilabelError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "turn",
        help="turn a label file written on a rotated video's sideways frames upright",
        description=(
            "A phone stores its video sideways with a rotation that shows it upright; every "
            "tuilabel reader shows it upright, and label coordinates are upright ones. A "
            "labeler that showed such a video as stored (before it turned rotated videos "
            "upright) wrote sideways coordinates: this writes a new label file with every "
            "point turned as the video's frames are (its journaled edits too)."
        ),
    )
    p.add_argument("file", type=Path, metavar="FILE", help="the label file as written")
    p.add_argument("--video", type=Path, required=True, help="the video it labels")
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        required=True,
        metavar="OUT",
        help="the label file to write (never an existing one)",
    )
    p.add_argument(
        "--turns",
        type=int,
        choices=(1, 2, 3),
        help="quarter turns counter-clockwise (default: the video's own, from its display matrix)",
    )
    p.set_defaults(func=cmd_turn)


def cmd_turn(args: argparse.Namespace) -> int:
    from ..core.frames import open_frames
    from ..core.labels import format_labels, read_labels
    from ..core.store import journal_path, load_labels
    from ..core.turn import turn_labels, turned_size, upright_share
    from .common import check_outputs, write_output

    if not Path(args.file).is_file() and not journal_path(args.file).is_file():
        raise TuilabelError(f"{args.file}: no such label file")
    out = Path(args.out)
    check_outputs([out], [args.file, args.video])
    if out.exists():
        raise OutputError(
            f"{out}: exists; tuilabel turn writes only new label files (remove it or give "
            "another -o)"
        )
    with open_frames(args.video, random_access=True) as src:  # (PyAV's, where it reads it)
        upright = src.info.size_wh
        own, stored = getattr(src, "turns", 0), getattr(src, "stored_wh", upright)
    turns = args.turns if args.turns is not None else own
    if turns == 0:
        raise TuilabelError(
            f"{args.video}: its frames are stored upright (no rotation in its display "
            "matrix), so its label files need no turn; --turns K turns one anyway"
        )
    if args.turns is not None and turned_size(stored, turns) != upright:
        raise TuilabelError(
            f"{args.video}: is shown {upright[0]}x{upright[1]}; {turns} quarter turn(s) of its "
            f"stored {stored[0]}x{stored[1]} frames would not fit it"
        )
    labels, notes = load_labels(args.file, stored)  # in the stored frames' coordinates
    for note in notes:
        print(note)
    turned = turn_labels(labels, turns, stored)
    write_output(out, format_labels(turned), [args.file, args.video])
    read_labels(out, upright)  # what we write, we read back
    before, after = upright_share(labels), upright_share(turned)
    print(
        f"turned {len(labels)} frame(s) of {args.file} {turns} quarter turn(s) counter-"
        f"clockwise, from the stored {stored[0]}x{stored[1]} frames to the "
        f"{upright[0]}x{upright[1]} shown, into {out}"
    )
    if before is not None and after is not None:
        print(
            f"lines starting at the bottom of the frame: {before:.0%} as written, "
            f"{after:.0%} turned"
        )
        if after < before:
            print(
                f"warning: {args.file} looked more upright as it was; check {out} in the "
                "labeler before using it"
            )
    return 0
