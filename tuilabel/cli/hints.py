"""``tuilabel hints``: per-frame trouble measures and flags of a video."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import OutputError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "hints",
        help="per-frame motion blur, glare and bright-spot measures and flags of a video",
        description=(
            "One row per frame: frame, sharpness (variance of the Laplacian), "
            "sharpness_ratio (against the video's running median), glare (share of the "
            "frame in large saturated regions), bright_spots (small saturated regions), "
            "exposure (mean brightness 0..1), motion_px (camera shift since the previous "
            "frame) and flags (schema issue keys, ';'-separated). See the README for the "
            "thresholds."
        ),
    )
    p.add_argument("video", type=Path, metavar="VIDEO", help="a video or an image folder")
    p.add_argument("-o", "--out", type=Path, metavar="CSV", help="write here (default stdout)")
    p.set_defaults(func=cmd_hints)


def cmd_hints(args: argparse.Namespace) -> int:
    from ..core.frames import open_frames
    from ..core.hints import format_hints, suggested_issues, video_hints
    from .common import EXIT_INTERRUPTED, Interrupt, Progress, check_outputs, write_output

    if args.out is not None:
        if args.out.is_dir():
            raise OutputError(f"{args.out}: is a folder; -o names the CSV file to write")
        check_outputs([args.out], [args.video])
    with open_frames(args.video) as src, Interrupt() as interrupted:
        hints = video_hints(src, Progress("frames"), interrupted)
    if interrupted.cancelled:
        print("tuilabel: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    text = format_hints(hints)
    if args.out is None:
        sys.stdout.write(text)
    else:
        write_output(args.out, text, [args.video])
        issues = ", ".join(suggested_issues(hints)) or "none"
        print(f"wrote {len(hints)} frame(s) to {args.out}; the frames suggest: {issues}")
    return 0
