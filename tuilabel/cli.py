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
    p.set_defaults(func=cmd_track)


def _track_config(args: argparse.Namespace):
    from dataclasses import replace

    from .core.lk import TrackConfig

    cfg = TrackConfig.thesis() if args.thesis else TrackConfig()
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
    p.add_argument("--thesis", action="store_true", help="track with the thesis's tracker")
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

    app = make_app(
        args.path, annotator, args.labels, config, TrackConfig.thesis() if args.thesis else None
    )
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
