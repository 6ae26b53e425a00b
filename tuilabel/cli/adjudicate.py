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
    p.add_argument("video", type=Path, metavar="VIDEO")
    p.add_argument("a", type=Path, metavar="A", help="annotator A's label file")
    p.add_argument("b", type=Path, metavar="B", help="annotator B's label file")
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        metavar="OUT",
        help="the consensus label file (default VIDEO_STEM.consensus.labels.csv beside the "
        "video; never A or B); the adjudication's row goes to schema.csv in its folder",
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
    )
    app.use_renderer(probe(args.render))
    app.run()
    if app.exit_error:
        print(f"tuilabel: error: {app.exit_error}", file=sys.stderr)
    return app.return_code or 0
