"""``tuilabel adjudicate``: two annotators' labels of a video made into one consensus file."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .common import arg_number
from .label import add_screen_options


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "adjudicate",
        help="review two annotators' paths worst frames first; write one consensus file",
        description=(
            "Open the labeler on a consensus label file (OUT) with A's paths (red) and B's "
            "(blue) drawn under it. Frames where A and B agree (IoU >= --below) are decided "
            "as their mean line ('auto'); n / N visit the others worst first, 1 / 2 / 3 take "
            "A's, B's or the mean, and any edit key edits the frame as the labeler does. "
            "OUT is an ordinary label file with a trailing column decided "
            "(a, b, mean, edited, auto); an existing OUT is resumed. Press ? for keys."
        ),
    )
    p.add_argument(
        "video",
        type=Path,
        metavar="VIDEO",
        help="a video (or image folder), or a folder of videos and its subfolders with "
        "--annotators: the list of the videos both labeled",
    )
    p.add_argument("a", type=Path, metavar="A", nargs="?", help="annotator A's label file")
    p.add_argument("b", type=Path, metavar="B", nargs="?", help="annotator B's label file")
    p.add_argument(
        "--annotators",
        nargs=2,
        metavar=("A_NAME", "B_NAME"),
        help="instead of A and B: their files by name, VIDEO_STEM.A_NAME.labels.csv and "
        "VIDEO_STEM.B_NAME.labels.csv beside each video (or in --from DIR)",
    )
    p.add_argument(
        "--from",
        dest="from_dir",
        type=Path,
        metavar="DIR",
        help="with --annotators: A's and B's files are in DIR (with a folder of videos, in "
        "the subfolder of DIR that the video's is of it), as the labeler's --out DIR leaves "
        "them",
    )
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        metavar="OUT",
        help="the consensus label file (default VIDEO_STEM.consensus.labels.csv beside the "
        "video; never A or B); with a folder of videos, a folder: each video's consensus "
        "file in its subfolder of OUT. The adjudication's row goes to schema.csv beside it",
    )
    p.add_argument("--annotator", help="your name (default: your login name)")
    p.add_argument(
        "--below",
        type=arg_number(0, 1),
        default=0.9,
        help="frames whose IoU of A and B is below this need a person's decision; those at "
        "or above it are decided as the mean line (default 0.9)",
    )
    add_screen_options(p)
    p.set_defaults(func=cmd_adjudicate)


def cmd_adjudicate(args: argparse.Namespace) -> int:
    from ..core.errors import TuilabelError
    from ..core.lk import TrackConfig
    from ..tui.adjudication import AdjudicatorApp
    from ..tui.app import settings_from
    from ..tui.keymap import load_config
    from ..tui.probe import probe, require_terminal
    from ..tui.session import check_annotator, default_annotator

    config = load_config(args.config)
    if args.truecolor or config.settings.get("truecolor"):
        os.environ["COLORTERM"] = "truecolor"
    annotator = check_annotator(args.annotator or default_annotator())
    if args.from_dir is not None and args.annotators is None:
        raise TuilabelError("--from DIR is where --annotators' files are: name them too")
    require_terminal(args.render)
    app = AdjudicatorApp(
        args.video,
        args.a,
        args.b,
        args.out,
        annotator,
        args.below,
        settings_from(config),
        config.keymap,
        TrackConfig.named(args.tracker),
        names=tuple(args.annotators) if args.annotators else None,
        labels_dir=args.from_dir,
    )
    app.use_renderer(probe(args.render))
    app.run()
    if app.exit_error:
        print(f"tuilabel: error: {app.exit_error}", file=sys.stderr)
    return app.return_code or 0
