"""The batch tools: agree, sweep, knee, overlay, export, stats."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import TuilabelError
from .common import (
    HORIZON,
    WIDTH,
    Progress,
    arg_number,
    check_outputs,
    note,
    same_file,
    size_wh,
    write_output,
)


def _pair_inputs(pairs, args) -> list[Path]:
    return [Path(args.a), Path(args.b)] + [p for pair in pairs for p in (pair.a, pair.b)]


def _notes(results) -> None:
    for r in results:
        for text in r.notes:
            note(text)


def _names(args: argparse.Namespace) -> tuple[str, str] | None:
    return tuple(args.annotators) if args.annotators else None


def _pair_arguments(p: argparse.ArgumentParser) -> None:
    """What agree and sweep share: the two annotators' labels and how frames are compared."""
    p.add_argument(
        "a",
        metavar="A",
        help="a label file, or a folder: its label files and its subfolders' (each video by "
        "its path below the folder, paired with B's of the same path)",
    )
    p.add_argument("b", metavar="B", help="a label file, or a folder")
    p.add_argument("--horizon", type=HORIZON, help="horizon row (150 at 720 high)")
    p.add_argument(
        "--size",
        type=size_wh,
        metavar="WxH",
        help="frame size when the video is not found (1280x720)",
    )
    p.add_argument("--empty", choices=("zero", "skip"), default="zero")
    p.add_argument(
        "--per-path",
        action="store_true",
        help="also the IoU of each path with its partner (paths paired by the overlap of "
        "their polygons); the frame's score stays that of the union of its paths",
    )
    p.add_argument(
        "--annotators",
        nargs=2,
        metavar=("A_NAME", "B_NAME"),
        help="with folders: A's files are A_NAME's (VIDEO.A_NAME.labels.csv), B's B_NAME's; "
        "A and B may then be one folder, as the labeler leaves them beside the videos",
    )


def add_parsers(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "agree",
        help="inter-rater agreement: IoU of two annotators' paths",
        description="IoU per frame of A's and B's path polygons (frames labeled "
        "by either; a frame whose union is empty counts 0 unless --empty skip). "
        "A and B: two label files of one video, or two folders paired by video.",
    )
    _pair_arguments(p)
    p.add_argument("--width", type=WIDTH, help="max width, source px (300 at 1280 wide)")
    p.add_argument("--per-frame", type=Path, metavar="OUT.csv")
    p.add_argument(
        "--worst",
        type=arg_number(1, 10_000_000, integer=True),
        metavar="N",
        help="also list the N frames of lowest IoU (video, frame, IoU, A's and B's areas)",
    )
    p.set_defaults(func=cmd_agree)

    p = sub.add_parser(
        "sweep",
        help="IoU over the whole set for a range of max widths; knee",
        description="IoU over all frames for each max width (thesis Table "
        "3.8), its knee (kneed: concave, increasing), a PNG plot and the same "
        "curve in the terminal.",
    )
    _pair_arguments(p)
    p.add_argument("--widths", default="100:600:25", help="LO:HI:STEP or a list (100:600:25)")
    p.add_argument("-o", "--out", type=Path, metavar="sweep.csv")
    p.add_argument("--plot", type=Path, metavar="sweep.png")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("knee", help="the knee of a two-column (width, iou) table")
    p.add_argument("table", type=Path, metavar="TABLE.csv")
    p.set_defaults(func=cmd_knee)

    p = sub.add_parser(
        "overlay",
        help="review video: A's path red, B's blue, overlap mixed",
        description="Every frame of VIDEO with A's path polygon and line in red, B's in "
        "blue (their overlap mixed), the frame number and the frame's IoU; give -o OUT.mp4 "
        "or --frames DIR.",
    )
    p.add_argument("video", type=Path, metavar="VIDEO", help="the video the labels belong to")
    p.add_argument("a", type=Path, metavar="A", help="a label file of VIDEO")
    p.add_argument("b", type=Path, metavar="B", nargs="?", help="another one (optional)")
    p.add_argument("-o", "--out", type=Path, metavar="OUT.mp4")
    p.add_argument("--frames", type=Path, metavar="DIR", help="write PNG frames instead")
    p.add_argument("--width", type=WIDTH, help="max path width, source px (300 at 1280 wide)")
    p.set_defaults(func=cmd_overlay)

    p = sub.add_parser(
        "export",
        help="dataset export: frame images and binary path masks",
        description="For every labeled frame (or those numbered a multiple of --every N): the "
        "image and a 1-bit mask PNG "
        "(255 inside the path polygon), DATASET/images/VIDEO/FRAME and "
        "DATASET/masks/VIDEO/FRAME.png, plus manifest.csv. Resumable.",
    )
    p.add_argument(
        "videos",
        type=Path,
        metavar="VIDEOS",
        help="a video, or a folder of videos and its subfolders (a video in a subfolder is "
        "named in the dataset by its path below VIDEOS: images/2026-06-01/GX010001/...)",
    )
    p.add_argument(
        "labels",
        type=Path,
        metavar="LABELS",
        help="a label file, or a folder: a video's label file in the subfolder of LABELS "
        "that the video's is of VIDEOS (VIDEOS itself, where they lie beside the videos), "
        "or at the top of LABELS for a video whose name no other video of VIDEOS has",
    )
    p.add_argument("-o", "--out", type=Path, required=True, metavar="DATASET")
    p.add_argument(
        "--width",
        type=WIDTH,
        help="max path width, source px (default: each path's own, else 300 at 1280 wide)",
    )
    p.add_argument("--image-format", choices=("jpg", "png"), default="jpg")
    p.add_argument(
        "--workers",
        type=arg_number(1, 256, integer=True),
        help="processes (default: one per core)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster (tuilabel[dask])")
    p.add_argument("--annotator", help="whose label files, when LABELS holds several")
    p.add_argument(
        "--instances",
        action="store_true",
        help="masks: also DATASET/instances/VIDEO/FRAME.png, each path's index + 1 (lower "
        "index where paths overlap), and an instances column in manifest.csv",
    )
    p.add_argument(
        "--format",
        choices=("masks", "coco", "yolo", "cvat"),
        default="masks",
        help="masks: images + mask PNGs + manifest.csv (default); coco: images + "
        "annotations.json (RLE); yolo: images + labels/*.txt + data.yaml; cvat: "
        "annotations/VIDEO.xml (CVAT for video 1.1 polylines, no images)",
    )
    p.add_argument(
        "--every",
        type=arg_number(1, 10**6, integer=True),
        default=1,
        metavar="N",
        help="only the labeled frames whose number is a multiple of N (default 1: all; 30 "
        "at 30 fps: one a second, as neighbouring frames are near copies); the same frames "
        "for every annotator and format",
    )
    p.add_argument(
        "--val",
        type=lambda v: tuple(x.strip() for x in v.split(",") if x.strip()),
        default=(),
        metavar="VIDEO[,VIDEO...]",
        help="hold these videos (names without the suffix) out for validation, whole, and "
        "train on the others: a split column in manifest.csv, annotations_train.json and "
        "_val.json beside annotations.json, data.yaml's train and val folders",
    )
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("stats", help="labeling time and issue statistics from schema files")
    p.add_argument(
        "schemas",
        type=Path,
        nargs="+",
        metavar="SCHEMA",
        help="a schema.csv, or a folder: every schema.csv in it and its subfolders",
    )
    p.add_argument("-o", "--out", type=Path, metavar="REPORT_DIR")
    p.set_defaults(func=cmd_stats)


def cmd_agree(args: argparse.Namespace) -> int:
    import numpy as np

    from ..tools.agree import (
        agree_all,
        path_summary,
        per_frame_csv,
        per_path_csv,
        total_iou,
        worst_frames,
        worst_table,
    )
    from ..tools.pairs import pair_label_files

    pairs, unpaired = pair_label_files(Path(args.a), Path(args.b), _names(args))
    paths_out = None
    if args.per_path and args.per_frame:
        paths_out = args.per_frame.with_name(args.per_frame.stem + ".paths.csv")
    check_outputs([args.per_frame, paths_out], _pair_inputs(pairs, args))
    for u in unpaired:
        print(f"unpaired: {u}")
    results = agree_all(
        pairs, [args.width], args.size, args.horizon, args.empty, per_path=args.per_path
    )
    _notes(results)
    for r in results:
        with np.errstate(invalid="ignore"):
            mean = np.nanmean(r.iou[:, 0]) if len(r.iou) else float("nan")
        print(
            f"{r.key}: mean IoU {mean:.4f} over {int(np.sum(~np.isnan(r.iou[:, 0])))} "
            f"frames ({r.size_wh[0]}x{r.size_wh[1]}, horizon {r.horizon:g})"
        )
        if args.per_path:
            print(f"{r.key}: per path: {_path_words(r.path_iou())}")
    overall = total_iou(results)
    print(
        f"all: mean IoU {overall[0]:.4f} over "
        f"{sum(int(np.sum(~np.isnan(r.iou[:, 0]))) for r in results)} frames, "
        f"{len(results)} video(s)"
    )
    if args.per_path:
        every = [m for r in results for _, m in (r.per_path or [[]])[0]]
        print(f"all: per path: {_path_words(path_summary(every))}")
    if args.worst:
        rows = worst_frames(results, args.worst)
        print(f"the {len(rows)} worst frame(s):")
        print(worst_table(rows))
    if args.per_frame:
        write_output(args.per_frame, per_frame_csv(results), _pair_inputs(pairs, args))
        print(f"wrote {args.per_frame}")
    if paths_out is not None:
        write_output(paths_out, per_path_csv(results), _pair_inputs(pairs, args))
        print(f"wrote {paths_out}")
    return 0


def _path_words(summary: tuple[float, int, int, int]) -> str:
    mean, n, lone_a, lone_b = summary
    return (
        f"mean IoU {mean:.4f} over {n} paired path(s); unpaired: {lone_a} of A's, {lone_b} of B's"
    )


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..tools.agree import (
        agree_all,
        ascii_curve,
        find_knee,
        parse_widths,
        plot_png,
        table_csv,
        total_iou,
        total_path_iou,
    )
    from ..tools.pairs import pair_label_files

    widths = parse_widths(args.widths)
    pairs, unpaired = pair_label_files(Path(args.a), Path(args.b), _names(args))
    check_outputs([args.out, args.plot], _pair_inputs(pairs, args))
    if args.out is not None and args.plot is not None and same_file(args.out, args.plot):
        raise TuilabelError(f"-o and --plot name the same file {args.out}")
    for u in unpaired:
        print(f"unpaired: {u}")
    results = agree_all(
        pairs,
        widths,
        args.size,
        args.horizon,
        args.empty,
        progress=Progress("videos", 20),
        per_path=args.per_path,
    )
    _notes(results)
    ious = total_iou(results)
    path_ious = total_path_iou(results) if args.per_path else None
    print("max width  IoU" + ("     per path" if path_ious is not None else ""))
    for k, (w, i) in enumerate(zip(widths, ious, strict=True)):
        extra = f"   {path_ious[k]:.4f}" if path_ious is not None else ""
        print(f"{w:9g}  {i:.4f}{extra}")
    knee = find_knee(widths, ious) if len(widths) >= 3 else None
    print(f"knee: width {knee[0]:g}, IoU {knee[1]:.4f}" if knee else "knee: none found")
    print(ascii_curve(widths, ious, knee))
    if args.out:
        write_output(args.out, table_csv(widths, ious, path_ious), _pair_inputs(pairs, args))
        print(f"wrote {args.out}")
    if args.plot:
        plot_png(args.plot, widths, ious, knee)
        print(f"wrote {args.plot}")
    return 0


def cmd_knee(args: argparse.Namespace) -> int:
    from ..tools.agree import ascii_curve, find_knee, read_table

    xs, ys = read_table(args.table)
    knee = find_knee(xs, ys)
    if knee is None:
        print("knee: none found")
        return 0
    print(f"knee: width {knee[0]:g}, IoU {knee[1]:.4f}")
    print(ascii_curve(xs, ys, knee))
    return 0


def cmd_overlay(args: argparse.Namespace) -> int:
    from ..tools.overlay import render_overlay

    if (args.out is None) == (args.frames is None):
        raise TuilabelError("give -o OUT.mp4 or --frames DIR (one of them)")
    check_outputs([args.out, args.frames], [args.video, args.a, args.b])
    n = render_overlay(
        args.video, args.a, args.b, args.out, args.frames, args.width, progress=Progress("overlay")
    )
    print(f"wrote {args.out or args.frames} ({n} frames)")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from ..tools.export import plan, run_export, stored_warnings

    check_outputs([args.out], [args.videos, args.labels])
    jobs = plan(
        args.videos, args.labels, args.out, args.width, args.image_format, args.annotator,
        args.format, args.instances, args.every, args.val,
    )  # fmt: skip
    for warning in stored_warnings(jobs):
        print(f"tuilabel: warning: {warning}", file=sys.stderr)
    made = run_export(jobs, args.workers, args.scheduler, progress=Progress("videos", 2))
    if args.format == "masks":
        n = sum(1 for _ in open(made)) - 1
        print(f"exported {n} frames of {len(jobs)} video(s) to {args.out} ({made.name})")
    else:
        print(f"exported {len(jobs)} video(s) as {args.format} to {args.out} ({made.name})")
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    from ..tools import stats as st

    rows = st.load_rows(args.schemas)
    kept = [r for r in rows if not r.untouched]
    if not kept:
        raise TuilabelError(
            f"{', '.join(map(str, args.schemas))}: no row with a labeled frame, an issue or "
            f"a note ({len(rows)} of videos opened and left)"
        )
    if len(kept) < len(rows):
        print(
            f"left out {len(rows) - len(kept)} row(s) of videos opened and left (no labeled "
            "frame, issue or note)\n"
        )
    data = st.by_annotator(kept)
    tables = {
        "progress": st.progress_table(data),
        "time": st.time_table(data),
        "skewness": st.skew_table(data),
        "issues": st.issue_table(data),
        "issue_time": st.issue_time_table(data),
    }
    titles = {
        "progress": "Progress: videos labeled to the end, frames labeled of their frames",
        "time": "Label time per video (min) and seconds per frame (Table 3.2)",
        "skewness": "Skewness of label times (Table 3.3)",
        "issues": "Issue frequency, % of videos (Tables 3.5-3.6)",
        "issue_time": "Mean label time (min) by issue (Table 3.7)",
    }
    for key, df in tables.items():
        print(f"{titles[key]}\n{st.fmt_table(df, 3 if key == 'skewness' else 2)}\n")
    for s in data:
        print(f"Label times of {s.annotator}:\n{st.ascii_histogram(s.minutes)}\n")
    if args.out:
        outs = [args.out / f"{key}.csv" for key in tables]
        outs += [args.out / f"hist_{s.annotator}.png" for s in data]
        check_outputs([args.out, *outs], args.schemas)
        args.out.mkdir(parents=True, exist_ok=True)
        for key, df in tables.items():
            write_output(args.out / f"{key}.csv", df.to_csv(index=False, na_rep="NA"))
        for s in data:
            st.histogram_png(args.out / f"hist_{s.annotator}.png", s)
        print(f"wrote {len(tables)} tables and {len(data)} histogram(s) to {args.out}")
    return 0
