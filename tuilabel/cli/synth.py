"""``tuilabel synth``: render a forest-trail walk with known truth."""

from __future__ import annotations

import argparse
import time

from .common import Progress, arg_number, file_stem, size_wh


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "synth",
        help="render a forest-trail walk with known truth (video, truth labels, camera track)",
        description=(
            "Render a camera walking a forest trail: a textured perspective ground with a worn "
            "trail band, tree trunks with parallax, canopy; walking pace with bob and sway. "
            "Writes NAME.mp4 (MPEG-4 Part 2), NAME.truth.csv (the trail's true centre line per "
            "frame, label-file format, source=truth) and NAME.camera.csv (camera pose per "
            "frame, and each frame's glare strength and blur length)."
        ),
    )
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--seconds", type=arg_number(0, 3600, lo_open=True), default=10.0)
    p.add_argument("--fps", type=arg_number(1, 240), default=30.0)
    p.add_argument("--size", type=size_wh, default=(1280, 720), metavar="WxH")
    p.add_argument("--seed", type=arg_number(0, 2**32 - 1, integer=True), default=0)
    p.add_argument("--curves", action="store_true", help="a winding trail")
    p.add_argument("--glare", action="store_true", help="one glare burst")
    p.add_argument("--blur", action="store_true", help="motion-blur stretches")
    p.add_argument(
        "--obstacles", action="store_true", help="trunks at the trail's edge and logs across it"
    )
    p.add_argument(
        "--fork",
        action="store_true",
        help="a second trail branches off: truth path 1 where it is in view (first seen in "
        "the distance, its fork reaches the bottom halfway through)",
    )
    p.add_argument("--name", type=file_stem, help="file name stem (default walk-SEED)")
    p.add_argument(
        "--bitrate",
        type=arg_number(0.01, 1000),
        default=12.0,
        metavar="MBIT",
        help="video bit rate in Mbit/s (12; 0.01..1000)",
    )
    p.set_defaults(func=cmd_synth)


def cmd_synth(args: argparse.Namespace) -> int:
    from ..synth import WalkSpec, write_walk

    spec = WalkSpec(
        args.seconds,
        args.fps,
        args.size,
        args.seed,
        args.curves,
        args.glare,
        args.blur,
        args.obstacles,
        args.fork,
    )
    t0 = time.monotonic()
    files = write_walk(
        spec,
        args.out,
        args.name,
        progress=Progress("rendering", 60),
        bitrate=int(args.bitrate * 1e6),
    )
    dt = time.monotonic() - t0
    print(
        f"wrote {files.video} ({spec.n_frames} frames, {files.video.stat().st_size / 1e6:.1f} "
        f"MB, {spec.n_frames / dt:.0f} frames/s), {files.truth.name}, {files.camera.name}"
    )
    return 0
