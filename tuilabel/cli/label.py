"""``tuilabel label``: the labeler."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..core.errors import BadRowsError, TuilabelError
from .common import TRACKERS


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "label",
        help="the labeler: a keyboard-only terminal app (works over SSH and in tmux)",
        description=(
            "Label the walking path of a video, an image folder, or a folder of videos and "
            "its subfolders (project mode). The label file defaults to "
            "VIDEO_STEM.ANNOTATOR.labels.csv beside the video; the schema file is schema.csv "
            "in the video's folder (both in --out DIR if given, in the subfolder of DIR that "
            "the video's is of the project's). Press ? for keys."
        ),
    )
    p.add_argument(
        "path", metavar="PATH", help="video, image folder, or folder of videos (at any depth)"
    )
    p.add_argument("--annotator", help="your name (default: your login name)")
    p.add_argument("--labels", metavar="FILE", help="label file (default: beside the video)")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="put the label files (VIDEO_STEM.ANNOTATOR.labels.csv) and schema.csv in DIR, "
        "made if need be, not beside the videos: for videos in a folder you can read but "
        "not write",
    )
    add_screen_options(p)
    p.add_argument(
        "--drop-bad-rows",
        action="store_true",
        help="open a label file that has rows the reader refuses with those rows moved to "
        "a side file beside it (FILE.bad-rows.csv, never overwritten); without it you are "
        "asked (in a terminal) or told how",
    )
    p.set_defaults(func=cmd_label)


def add_screen_options(p: argparse.ArgumentParser) -> None:
    """What every command that opens the labeler takes: how it draws, its config, the
    tracker behind ``t``."""
    p.add_argument(
        "--render",
        choices=("auto", "halfblock", "sixel", "kitty"),
        default="auto",
        help="how frames are drawn: auto (default) asks the terminal and uses sixel or kitty "
        "graphics where it has them, half blocks elsewhere (always inside tmux)",
    )
    p.add_argument(
        "--config",
        metavar="FILE",
        type=Path,
        help="TOML config: [keys] remaps bindings, [settings] (default "
        "~/.config/tuilabel/config.toml)",
    )
    p.add_argument(
        "--truecolor",
        action="store_true",
        help="force 24-bit colour (SSH does not forward COLORTERM)",
    )
    p.add_argument(
        "--tracker",
        choices=TRACKERS,
        default="robust",
        help="robust: points moved by the local ground motion (default); points: "
        "each by its own LK window; thesis: the thesis's tracker exactly",
    )


def cmd_label(args: argparse.Namespace) -> int:
    from ..core.lk import TrackConfig
    from ..tui.keymap import load_config
    from ..tui.session import check_annotator, default_annotator

    if not Path(args.path).exists():
        raise TuilabelError(f"{args.path}: no such video, image folder or folder of videos")
    config = load_config(args.config)
    if args.truecolor or config.settings.get("truecolor"):
        os.environ["COLORTERM"] = "truecolor"
    annotator = check_annotator(args.annotator or default_annotator())
    from ..tui.app import make_app
    from ..tui.probe import probe, require_terminal

    require_terminal(args.render)

    def build(set_aside: bool):
        track = TrackConfig.named(args.tracker)
        return make_app(args.path, annotator, args.labels, config, track, set_aside, out=args.out)

    try:
        app = build(args.drop_bad_rows)
    except BadRowsError as e:
        if not _ask_set_aside(e):
            raise TuilabelError(
                f"{e} — to open it with those rows moved to {Path(e.file).name}.bad-rows.csv "
                "beside it, add --drop-bad-rows"
            ) from None
        app = build(True)
    app.use_renderer(probe(args.render))  # bad files are told before the terminal is asked
    app.run()
    if app.exit_error:
        print(f"tuilabel: error: {app.exit_error}", file=sys.stderr)
    # Textual sets 1 after an internal error (it has printed the traceback); the journal
    # keeps every committed edit, and the next start replays it.
    return app.return_code or 0


def _ask_set_aside(e: BadRowsError) -> bool:
    """In a terminal, show the bad rows and ask whether to open the file without them."""
    if not (sys.stdin.isatty() and sys.stderr.isatty()):
        return False
    print(f"tuilabel: {e}", file=sys.stderr)
    prompt = (
        f"Open it with the {e.n_rows} bad row(s) moved to {Path(e.file).name}.bad-rows.csv "
        "beside it (the rest kept as they are)? [y/N] "
    )
    try:
        answer = input(prompt)
    except EOFError:
        return False
    return answer.strip().lower() in ("y", "yes")
