"""``tuilabel import``: label files from CVAT XML (for video 1.1, for images 1.1)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import OutputError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "import",
        help="label files from CVAT XML (CVAT for video 1.1 / for images 1.1 polylines)",
        description=(
            "Read the polylines of a CVAT for video 1.1 (tracks) or CVAT for images 1.1 "
            "file into a tuilabel label file: one path per track (or per polyline of an "
            "image), lines of more than 10 points resampled to 10 along their length, other "
            "shapes listed and skipped. Our own 'export --format cvat' comes back exactly."
        ),
    )
    p.add_argument("file", type=Path, metavar="FILE", help="a CVAT XML file")
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        required=True,
        metavar="LABELS",
        help="the label file to write (never an existing one), or a folder: then "
        "VIDEO_STEM.ANNOTATOR.labels.csv in it",
    )
    p.add_argument(
        "--video",
        type=Path,
        help="the video the labels belong to: frames and points are checked against it",
    )
    p.add_argument("--annotator", help="the annotator's name in the file name (with a folder)")
    p.set_defaults(func=cmd_import)


def cmd_import(args: argparse.Namespace) -> int:
    from ..core.frames import open_frames
    from ..core.labels import format_labels, read_labels
    from ..tools.formats import read_cvat
    from ..tui.session import check_annotator, default_annotator
    from .common import check_outputs, write_output

    n_frames = size = None
    if args.video is not None:
        with open_frames(args.video) as src:
            n_frames, size = src.info.frame_count, src.info.size_wh
    got = read_cvat(args.file, n_frames, size)
    out = Path(args.out)
    if out.is_dir():
        # A task's name may be a path (our export of a project's tree names a task
        # 2026-06-01/GX010001; CVAT takes any text): its last part, in the folder given.
        task = Path(got.task.replace("\\", "/")).name
        stem = args.video.stem if args.video is not None else (
            task if task not in ("", ".", "..") else args.file.stem
        )  # fmt: skip
        annotator = check_annotator(args.annotator or default_annotator())
        out = out / f"{stem}.{annotator}.labels.csv"
    if out.exists():
        raise OutputError(
            f"{out}: exists; tuilabel import writes only new label files (remove it or "
            "give another -o)"
        )
    check_outputs([out], [args.file, args.video])
    text = format_labels(got.labels)
    write_output(out, text, [args.file, args.video])
    read_labels(out, got.size_wh)  # what we write, we read back
    per_frame = [len(got.labels[f].paths) for f in got.labels.frames]
    kind = "CVAT for video 1.1" if got.mode == "video" else "CVAT for images 1.1"
    print(
        f"imported {len(per_frame)} frame(s), {sum(per_frame)} path line(s) on them "
        f"(at most {max(per_frame, default=0)} a frame) from {args.file} ({kind}) into {out}"
    )
    if got.resampled:
        print(f"resampled {got.resampled} line(s) of more than 10 points to 10 along their length")
    if got.skipped:
        shapes = ", ".join(f"{k} {v}" for k, v in sorted(got.skipped.items()))
        print(f"skipped shapes other than polylines: {shapes}")
    return 0
