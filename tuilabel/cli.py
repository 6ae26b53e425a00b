"""The ``tuilabel`` command: one group, a few lines per subcommand over the core.

Every subcommand reports bad input as one line on stderr (``tuilabel: error: ...``) and exits
with status 2; it never leaves a label file half-written.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from .core.errors import TuilabelError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class Progress:
    """Progress of long work on stderr: one rewritten line on a terminal, else every 10%."""

    def __init__(self, what: str, min_total: int = 100, stream=None) -> None:
        self.what = what
        self.min_total = min_total
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._last_decile = -1
        self._last_t = 0.0

    def __call__(self, done: int, total: int) -> None:
        if total < self.min_total:
            return
        if self.tty:
            now = time.monotonic()
            if done < total and now - self._last_t < 0.1:
                return
            self._last_t = now
            end = "\n" if done >= total else ""
            self.stream.write(f"\r{self.what} {done}/{total}{end}")
            self.stream.flush()
        else:
            decile = done * 10 // max(total, 1)
            if decile != self._last_decile:
                self._last_decile = decile
                self.stream.write(f"{self.what} {done}/{total}\n")
                self.stream.flush()


class Interrupt:
    """Turns Ctrl-C into a cancel flag, so that work already done can still be saved."""

    def __init__(self) -> None:
        self.cancelled = False
        self._old: Callable | int | None = None

    def __enter__(self) -> Interrupt:
        self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if self.cancelled:  # a second Ctrl-C: stop at once
            raise KeyboardInterrupt
        self.cancelled = True

    def __exit__(self, *exc: object) -> None:
        signal.signal(signal.SIGINT, self._old)

    def __call__(self) -> bool:
        return self.cancelled


# --------------------------------------------------------------------------- track


def _add_track(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "track",
        help="propagate label points forward (and blend back to a later keyframe), headless",
        description=(
            "Track the points of frame F forward N frames with pyramidal Lucas-Kanade, or with "
            "--to K (a manual keyframe) track forward from F and backward from K and blend the "
            "two over the frames between (thesis eq. 2.7-2.8). Results are written into the "
            "label file atomically; one line per stop event is printed."
        ),
    )
    p.add_argument("video", metavar="VIDEO", help="video file or folder of images")
    p.add_argument("--labels", required=True, metavar="FILE", help="label CSV (read and updated)")
    p.add_argument(
        "--from",
        dest="start",
        type=int,
        metavar="F",
        help="frame to track from (default: the last keyframe, or with --to K the "
        "keyframe before K)",
    )
    p.add_argument("--frames", type=int, metavar="N", help="frames to track forward (default 30)")
    p.add_argument(
        "--to",
        type=int,
        metavar="K",
        help="a later manual keyframe: forward pass then backward blend F..K",
    )
    p.add_argument(
        "--no-fb-check",
        action="store_true",
        help="stop only on LK status, not on forward-backward error",
    )
    p.add_argument("--fb-threshold", type=float, metavar="PX", help="forward-backward limit (2)")
    p.add_argument("--win-size", type=int, metavar="PX", help="LK window size (21)")
    p.add_argument("--levels", type=int, metavar="L", help="LK pyramid levels above full (3)")
    p.add_argument(
        "--thesis",
        action="store_true",
        help="the thesis's tracker exactly: plain LK, status only, no prediction",
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="move points by the local ground motion (many features, RANSAC); the first "
        "point is dropped, not stopped at, when the second comes down to it",
    )
    p.set_defaults(func=cmd_track)


def _track_config(args: argparse.Namespace):
    from dataclasses import replace

    from .core.lk import TrackConfig

    if args.thesis and args.robust:
        raise TuilabelError("--thesis and --robust exclude each other")
    cfg = (
        TrackConfig.thesis()
        if args.thesis
        else (TrackConfig.robust() if args.robust else TrackConfig())
    )
    changes = {}
    if args.no_fb_check:
        changes["fb_check"] = False
    if args.fb_threshold is not None:
        changes["fb_threshold"] = args.fb_threshold
    if args.win_size is not None:
        changes["win_size"] = args.win_size
    if args.levels is not None:
        changes["max_level"] = args.levels
    try:
        return replace(cfg, **changes)
    except ValueError as e:
        raise TuilabelError(str(e)) from None


def _print_stop(stop, out=None) -> None:
    out = out or sys.stdout
    fields = [f"frame={stop.frame}"]
    if stop.path is not None:
        fields.append(f"path={stop.path}")
    if stop.point is not None:
        fields.append(f"point={stop.point}")
    if stop.pid is not None:
        fields.append(f"pid={stop.pid}")
    fields.append(f"reason={stop.reason}")
    from .core.track import REASON_TEXT

    text = REASON_TEXT.get(stop.reason, stop.reason)
    detail = f" ({stop.detail})" if stop.detail else ""
    print("stop " + " ".join(fields) + f": {text}{detail}", file=out)


def cmd_track(args: argparse.Namespace) -> int:
    from .core.frames import open_frames
    from .core.labels import LabelStore
    from .core.track import CANCELLED, backward_blend, propagate

    cfg = _track_config(args)
    if args.to is not None and args.frames is not None:
        raise TuilabelError("--frames and --to K exclude each other (--to tracks up to K)")
    if args.frames is not None and args.frames < 1:
        raise TuilabelError(f"--frames must be >= 1, got {args.frames}")
    with open_frames(args.video) as src:
        n_frames = src.info.frame_count
        store = LabelStore(args.labels, src.info.size_wh)
        labels = store.labels
        if store.recovered:
            print(
                f"recovered {store.recovered} journaled edit(s) into {args.labels}", file=sys.stderr
            )
        if not labels.frames:
            raise TuilabelError(f"{args.labels}: no labeled frames; place points first")
        for name, value in (("--from", args.start), ("--to", args.to)):
            if value is not None and not 0 <= value < n_frames:
                raise TuilabelError(
                    f"{name} {value} is outside the video's frames 0..{n_frames - 1}"
                )
        keyframes = labels.keyframes()
        start = args.start
        if args.to is not None:
            k = args.to
            if k not in labels or not labels[k].is_keyframe:
                raise TuilabelError(
                    f"--to {k}: frame {k} of {args.labels} is not a manual keyframe"
                )
            j = labels.previous_keyframe(k)
            if start is None:
                start = j
            if start is None or start >= k:
                raise TuilabelError(f"--to {k} needs an earlier keyframe to blend from")
            if j != start:
                raise TuilabelError(
                    f"frame {j} between {start} and {k} is a keyframe; the blend runs between "
                    f"consecutive keyframes (use --from {j})"
                )
        elif start is None:
            start = keyframes[-1] if keyframes else max(labels.frames)
        if start not in labels:
            raise TuilabelError(f"--from {start}: frame {start} of {args.labels} has no points")

        with Interrupt() as interrupted:
            progress = Progress("tracking")
            if args.to is None:
                n = args.frames or 30
                later = [f for f in keyframes if f > start]
                run = propagate(
                    src,
                    start,
                    labels[start],
                    n,
                    cfg,
                    stop_at=later,
                    progress=progress,
                    cancel=interrupted,
                )
                edits = dict(run.frames)
                stops = [run.stop] if run.stop is not None else []
                cancelled = run.stop is not None and run.stop.reason == CANCELLED
                summary = f"tracked {len(edits)} frame(s) from {start}" + (
                    f" to {max(edits)}" if edits else ""
                )
            else:
                res = backward_blend(
                    src, labels, args.to, cfg, progress=progress, cancel=interrupted
                )
                edits = res.edits
                stops = [r.stop for r in (res.forward,) if r is not None and r.stop is not None]
                cancelled = interrupted.cancelled
                if res.backward is not None:
                    for f, p, pid, reason in res.backward.dropped:
                        print(
                            f"dropped frame={f} path={p} pid={pid} reason={reason} (backward pass)"
                        )
                n_blend = sum(
                    1
                    for v in edits.values()
                    if v is not None and any(pl.source == "blended" for pl in v.paths)
                )
                summary = (
                    f"blended frames {start + 1}..{args.to - 1}: {n_blend} blended, "
                    f"{sum(1 for v in edits.values() if v is None)} left unlabeled"
                )
        for stop in stops:
            if stop.reason != CANCELLED:
                _print_stop(stop)
        if edits:
            store.commit(edits)
        store.save()
        print(f"{summary}; wrote {args.labels}")
        if cancelled:
            print("tuilabel: interrupted; the frames tracked so far were saved", file=sys.stderr)
            return EXIT_INTERRUPTED
    return 0


# --------------------------------------------------------------------------- label


def _add_label(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "label",
        help="the labeler: a keyboard-only terminal app (works over SSH and in tmux)",
        description=(
            "Label the walking path of a video, an image folder, or a folder of videos "
            "(project mode). The label file defaults to VIDEO_STEM.ANNOTATOR.labels.csv beside "
            "the video; the schema file is schema.csv in the video's folder. Press ? for keys."
        ),
    )
    p.add_argument("path", metavar="PATH", help="video, image folder, or folder of videos")
    p.add_argument("--annotator", help="your name (default: your login name)")
    p.add_argument("--labels", metavar="FILE", help="label file (default: beside the video)")
    p.add_argument(
        "--render",
        choices=("auto", "halfblock", "sixel", "kitty"),
        default="auto",
        help="how frames are drawn (default auto: half-block cells, everywhere)",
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
        choices=("robust", "points", "thesis"),
        default="robust",
        help="robust: points moved by the local ground motion (default); points: "
        "each by its own LK window; thesis: the thesis's tracker exactly",
    )
    p.set_defaults(func=cmd_label)


def cmd_label(args: argparse.Namespace) -> int:
    from .core.lk import TrackConfig
    from .tui.keymap import load_config
    from .tui.session import check_annotator, default_annotator

    if args.render in ("sixel", "kitty"):
        raise TuilabelError(
            f"--render {args.render}: graphics protocols are not built into this version; "
            "--render halfblock works in every terminal, tmux and SSH"
        )
    config = load_config(args.config)
    if args.truecolor or config.settings.get("truecolor"):
        os.environ["COLORTERM"] = "truecolor"
    annotator = check_annotator(args.annotator or default_annotator())
    from .tui.app import make_app

    tracker = {"robust": TrackConfig.robust, "points": TrackConfig, "thesis": TrackConfig.thesis}
    app = make_app(args.path, annotator, args.labels, config, tracker[args.tracker]())
    app.run()
    return 0


# --------------------------------------------------------------------------- synth


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size {text!r} is not WIDTHxHEIGHT (e.g. 1280x720)"
        ) from None
    if not (16 <= w <= 7680 and 16 <= h <= 4320) or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"size {text!r}: even width and height, 16..7680x4320")
    return w, h


def _add_synth(sub: argparse._SubParsersAction) -> None:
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
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--curves", action="store_true", help="a winding trail")
    p.add_argument("--glare", action="store_true", help="one glare burst")
    p.add_argument("--blur", action="store_true", help="motion-blur stretches")
    p.add_argument(
        "--obstacles", action="store_true", help="trunks at the trail's edge and logs across it"
    )
    p.add_argument("--name", help="file name stem (default walk-SEED)")
    p.add_argument(
        "--bitrate", type=float, default=12.0, metavar="MBIT", help="video bit rate in Mbit/s (12)"
    )
    p.set_defaults(func=cmd_synth)


def cmd_synth(args: argparse.Namespace) -> int:
    from .synth import WalkSpec, write_walk

    if not 0 < args.seconds <= 3600 or not 1 <= args.fps <= 240:
        raise TuilabelError("--seconds must be in (0, 3600] and --fps in [1, 240]")
    spec = WalkSpec(
        args.seconds,
        args.fps,
        args.size,
        args.seed,
        args.curves,
        args.glare,
        args.blur,
        args.obstacles,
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


# --------------------------------------------------------------------------- batch tools


def _add_batch(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "agree",
        help="inter-rater agreement: IoU of two annotators' paths",
        description="IoU per frame of A's and B's path polygons (frames labeled "
        "by either; a frame whose union is empty counts 0 unless --empty skip). "
        "A and B: two label files of one video, or two folders paired by video.",
    )
    p.add_argument("a", metavar="A")
    p.add_argument("b", metavar="B")
    p.add_argument("--width", type=float, help="max width, source px (300 at 1280 wide)")
    p.add_argument("--horizon", type=float, help="horizon row (150 at 720 high)")
    p.add_argument("--per-frame", type=Path, metavar="OUT.csv")
    p.add_argument("--empty", choices=("zero", "skip"), default="zero")
    p.add_argument(
        "--size",
        type=_size,
        metavar="WxH",
        help="frame size when the video is not found (1280x720)",
    )
    p.set_defaults(func=cmd_agree)

    p = sub.add_parser(
        "sweep",
        help="IoU over the whole set for a range of max widths; knee",
        description="IoU over all frames for each max width (thesis Table "
        "3.8), its knee (kneed: concave, increasing), a PNG plot and the same "
        "curve in the terminal.",
    )
    p.add_argument("a", metavar="A")
    p.add_argument("b", metavar="B")
    p.add_argument("--widths", default="100:600:25", help="LO:HI:STEP or a list (100:600:25)")
    p.add_argument("--horizon", type=float)
    p.add_argument("--size", type=_size, metavar="WxH")
    p.add_argument("--empty", choices=("zero", "skip"), default="zero")
    p.add_argument("-o", "--out", type=Path, metavar="sweep.csv")
    p.add_argument("--plot", type=Path, metavar="sweep.png")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("knee", help="the knee of a two-column (width, iou) table")
    p.add_argument("table", type=Path, metavar="TABLE.csv")
    p.set_defaults(func=cmd_knee)

    p = sub.add_parser("overlay", help="review video: A's path red, B's blue, overlap mixed")
    p.add_argument("video", type=Path, metavar="VIDEO")
    p.add_argument("a", type=Path, metavar="A")
    p.add_argument("b", type=Path, metavar="B", nargs="?")
    p.add_argument("-o", "--out", type=Path, metavar="OUT.mp4")
    p.add_argument("--frames", type=Path, metavar="DIR", help="write PNG frames instead")
    p.add_argument("--width", type=float)
    p.set_defaults(func=cmd_overlay)

    p = sub.add_parser(
        "export",
        help="dataset export: frame images and binary path masks",
        description="For every labeled frame: the image and a 1-bit mask PNG "
        "(255 inside the path polygon), DATASET/images/VIDEO/FRAME and "
        "DATASET/masks/VIDEO/FRAME.png, plus manifest.csv. Resumable.",
    )
    p.add_argument("videos", type=Path, metavar="VIDEOS", help="a video or a folder of videos")
    p.add_argument("labels", type=Path, metavar="LABELS", help="a label file or a folder")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="DATASET")
    p.add_argument("--width", type=float)
    p.add_argument("--image-format", choices=("jpg", "png"), default="jpg")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster (tuilabel[dask])")
    p.add_argument("--annotator", help="whose label files, when LABELS holds several")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("stats", help="labeling time and issue statistics from schema files")
    p.add_argument("schemas", type=Path, nargs="+", metavar="SCHEMA")
    p.add_argument("-o", "--out", type=Path, metavar="REPORT_DIR")
    p.set_defaults(func=cmd_stats)


def cmd_agree(args: argparse.Namespace) -> int:
    import numpy as np

    from .core.labels import atomic_write_text
    from .tools.agree import agree_all, per_frame_csv, total_iou
    from .tools.pairs import pair_label_files

    pairs, unpaired = pair_label_files(Path(args.a), Path(args.b))
    for u in unpaired:
        print(f"unpaired: {u}")
    results = agree_all(pairs, [args.width], args.size, args.horizon, args.empty)
    for r in results:
        with np.errstate(invalid="ignore"):
            mean = np.nanmean(r.iou[:, 0]) if len(r.iou) else float("nan")
        print(
            f"{r.key}: mean IoU {mean:.4f} over {int(np.sum(~np.isnan(r.iou[:, 0])))} "
            f"frames ({r.size_wh[0]}x{r.size_wh[1]}, horizon {r.horizon:g})"
        )
    overall = total_iou(results)
    print(
        f"all: mean IoU {overall[0]:.4f} over "
        f"{sum(int(np.sum(~np.isnan(r.iou[:, 0]))) for r in results)} frames, "
        f"{len(results)} video(s)"
    )
    if args.per_frame:
        atomic_write_text(args.per_frame, per_frame_csv(results))
        print(f"wrote {args.per_frame}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .core.labels import atomic_write_text
    from .tools.agree import (
        agree_all,
        ascii_curve,
        find_knee,
        parse_widths,
        plot_png,
        table_csv,
        total_iou,
    )
    from .tools.pairs import pair_label_files

    widths = parse_widths(args.widths)
    pairs, unpaired = pair_label_files(Path(args.a), Path(args.b))
    for u in unpaired:
        print(f"unpaired: {u}")
    results = agree_all(
        pairs, widths, args.size, args.horizon, args.empty, progress=Progress("videos", 20)
    )
    ious = total_iou(results)
    print("max width  IoU")
    for w, i in zip(widths, ious, strict=True):
        print(f"{w:9g}  {i:.4f}")
    knee = find_knee(widths, ious) if len(widths) >= 3 else None
    print(f"knee: width {knee[0]:g}, IoU {knee[1]:.4f}" if knee else "knee: none found")
    print(ascii_curve(widths, ious, knee))
    if args.out:
        atomic_write_text(args.out, table_csv(widths, ious))
        print(f"wrote {args.out}")
    if args.plot:
        plot_png(args.plot, widths, ious, knee)
        print(f"wrote {args.plot}")
    return 0


def cmd_knee(args: argparse.Namespace) -> int:
    from .tools.agree import ascii_curve, find_knee, read_table

    xs, ys = read_table(args.table)
    knee = find_knee(xs, ys)
    if knee is None:
        print("knee: none found")
        return 0
    print(f"knee: width {knee[0]:g}, IoU {knee[1]:.4f}")
    print(ascii_curve(xs, ys, knee))
    return 0


def cmd_overlay(args: argparse.Namespace) -> int:
    from .tools.overlay import render_overlay

    if (args.out is None) == (args.frames is None):
        raise TuilabelError("give -o OUT.mp4 or --frames DIR (one of them)")
    n = render_overlay(
        args.video, args.a, args.b, args.out, args.frames, args.width, progress=Progress("overlay")
    )
    print(f"wrote {args.out or args.frames} ({n} frames)")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from .tools.export import plan, run_export

    if args.workers is not None and args.workers < 1:
        raise TuilabelError(f"--workers must be >= 1, got {args.workers}")
    jobs = plan(args.videos, args.labels, args.out, args.width, args.image_format, args.annotator)
    manifest = run_export(jobs, args.workers, args.scheduler, progress=Progress("videos", 2))
    n = sum(1 for _ in open(manifest)) - 1
    print(f"exported {n} frames of {len(jobs)} video(s) to {args.out} ({manifest.name})")
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    from .tools import stats as st

    data = st.by_annotator(st.load_rows(args.schemas))
    tables = {
        "time": st.time_table(data),
        "skewness": st.skew_table(data),
        "issues": st.issue_table(data),
        "issue_time": st.issue_time_table(data),
    }
    titles = {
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
        args.out.mkdir(parents=True, exist_ok=True)
        from .core.labels import atomic_write_text

        for key, df in tables.items():
            atomic_write_text(args.out / f"{key}.csv", df.to_csv(index=False, na_rep="NA"))
        for s in data:
            st.histogram_png(args.out / f"hist_{s.annotator}.png", s)
        print(f"wrote {len(tables)} tables and {len(data)} histogram(s) to {args.out}")
    return 0


# --------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tuilabel",
        description="Keyboard-driven terminal labeler for walkable paths in video.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"tuilabel {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_label(sub)
    _add_track(sub)
    _add_synth(sub)
    _add_batch(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
