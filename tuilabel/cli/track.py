"""``tuilabel track``: propagate label points forward, or blend back to a later keyframe."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import TuilabelError
from .common import EXIT_INTERRUPTED, TRACKERS, Interrupt, Progress, arg_number, note


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "track",
        help="propagate label points forward (and blend back to a later keyframe), headless",
        description=(
            "Track the points of frame F forward N frames, or with --to K (a manual keyframe) "
            "track forward from F and backward from K and blend the two over the frames "
            "between (thesis eq. 2.7-2.8). The tracker is the labeler's default (robust) "
            "unless --tracker, --thesis or --robust says otherwise. Results are written into "
            "the label file atomically, under the label file's lock; one line per stop event "
            "is printed."
        ),
    )
    p.add_argument("video", metavar="VIDEO", help="video file or folder of images")
    p.add_argument("--labels", required=True, metavar="FILE", help="label CSV (read and updated)")
    p.add_argument(
        "--from",
        dest="start",
        type=arg_number(0, integer=True),
        metavar="F",
        help="frame to track from (default: the last keyframe, or with --to K the "
        "keyframe before K); with --to, any labeled frame before K with no keyframe between",
    )
    p.add_argument(
        "--frames",
        type=arg_number(1, 1_000_000, integer=True),
        metavar="N",
        help="frames to track forward (default 30)",
    )
    p.add_argument(
        "--to",
        type=arg_number(0, integer=True),
        metavar="K",
        help="a later manual keyframe: forward pass then backward blend F..K",
    )
    p.add_argument(
        "--no-fb-check",
        action="store_true",
        help="stop only on LK status, not on forward-backward error",
    )
    p.add_argument(
        "--fb-threshold",
        type=arg_number(0, 10_000, lo_open=True),
        metavar="PX",
        help="forward-backward limit (2)",
    )
    p.add_argument(
        "--win-size", type=arg_number(3, 201, integer=True), metavar="PX", help="LK window (21)"
    )
    p.add_argument(
        "--levels",
        type=arg_number(0, 8, integer=True),
        metavar="L",
        help="LK pyramid levels above full (3)",
    )
    p.add_argument(
        "--tracker",
        choices=TRACKERS,
        help="robust: points moved by the local ground motion (the labeler's default); "
        "points: each by its own LK window; thesis: the thesis's tracker exactly",
    )
    p.add_argument("--thesis", action="store_true", help="the same as --tracker thesis")
    p.add_argument("--robust", action="store_true", help="the same as --tracker robust")
    p.set_defaults(func=cmd_track)


def tracker_name(args: argparse.Namespace) -> str:
    named = {n for n, on in (("thesis", args.thesis), ("robust", args.robust)) if on}
    if args.tracker:
        named.add(args.tracker)
    if len(named) > 1:
        raise TuilabelError(f"choose one tracker: {' and '.join(sorted(named))} exclude each other")
    return named.pop() if named else "robust"


def track_config(args: argparse.Namespace):
    from dataclasses import replace

    from ..core.lk import TrackConfig

    cfg = TrackConfig.named(tracker_name(args))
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


def _print_adjustments(run, what: str) -> None:
    """What the boundary rules did to keep a pass's points in the frame, and the points it
    dropped, one line each (key=value, like the stop line)."""
    if run is None:
        return
    for f, p, pid, reason in run.dropped:
        print(f"dropped frame={f} path={p} pid={pid} reason={reason} ({what} pass)")
    for p, pid, a, b in run.held_spans():
        frames = f"{a}..{b}" if a != b else f"{a}"
        print(f"held frames={frames} path={p} pid={pid} at the frame's side ({what} pass)")


def _print_stop(stop, out=None) -> None:
    from ..core.track import REASON_TEXT

    out = out or sys.stdout
    fields = [f"frame={stop.frame}"]
    if stop.path is not None:
        fields.append(f"path={stop.path}")
    if stop.point is not None:
        fields.append(f"point={stop.point}")
    if stop.pid is not None:
        fields.append(f"pid={stop.pid}")
    fields.append(f"reason={stop.reason}")
    text = REASON_TEXT.get(stop.reason, stop.reason)
    detail = f" ({stop.detail})" if stop.detail else ""
    print("stop " + " ".join(fields) + f": {text}{detail}", file=out)


def _blend_start(labels, args, k: int) -> int:
    """The frame the blend to keyframe ``k`` starts from: ``--from`` (any labeled frame
    before k with no keyframe strictly between), else the keyframe before k."""
    if k not in labels or not labels[k].is_keyframe:
        raise TuilabelError(f"--to {k}: frame {k} of {args.labels} is not a manual keyframe")
    start = args.start if args.start is not None else labels.previous_keyframe(k)
    if start is None:
        raise TuilabelError(f"--to {k} needs an earlier keyframe (or --from F) to blend from")
    if start >= k:
        raise TuilabelError(f"--from {start} must come before --to {k}")
    between = [f for f in labels.keyframes() if start < f < k]
    if between:
        raise TuilabelError(
            f"frame {between[-1]} between {start} and {k} is a keyframe; the blend runs "
            f"between consecutive keyframes (use --from {between[-1]})"
        )
    return start


def cmd_track(args: argparse.Namespace) -> int:
    from ..core.frames import open_frames
    from ..core.store import LabelStore, journal_path

    cfg = track_config(args)
    if args.to is not None and args.frames is not None:
        raise TuilabelError("--frames and --to K exclude each other (--to tracks up to K)")
    label_path = Path(args.labels)
    # Tracking wants gray frames only: decode the luma plane, not BGR (core.frames).
    with open_frames(args.video, gray_only=True) as src:
        if not label_path.exists() and not journal_path(label_path).exists():
            raise TuilabelError(f"{label_path}: no such label file")
        n_frames = src.info.frame_count
        for name, value in (("--from", args.start), ("--to", args.to)):
            if value is not None and not 0 <= value < n_frames:
                raise TuilabelError(
                    f"{name} {value} is outside the video's frames 0..{n_frames - 1}"
                )
        store = LabelStore(label_path, src.info.size_wh, lock=True)
        try:
            return _track(args, src, store, n_frames, cfg)
        finally:
            store.close()


def _track(args, src, store, n_frames: int, cfg) -> int:
    from ..core.track import CANCELLED, backward_blend, propagate

    labels = store.labels
    if store.recovered:
        print(f"recovered {store.recovered} journaled edit(s) into {args.labels}", file=sys.stderr)
    for text in store.notices:
        note(text)
    if not labels.frames:
        raise TuilabelError(f"{args.labels}: no labeled frames; place points first")
    past = [f for f in labels.frames if f >= n_frames]
    if past:
        raise TuilabelError(
            f"{args.labels}: frame {min(past)} is past the end of {args.video} ({n_frames} frames)"
        )
    keyframes = labels.keyframes()
    start = args.start
    if args.to is not None:
        start = _blend_start(labels, args, args.to)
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
                src, start, labels[start], n, cfg, stop_at=later, progress=progress,
                cancel=interrupted,
            )  # fmt: skip
            edits = dict(run.frames)
            _print_adjustments(run, "forward")
            # A path that ended while the others went on is listed as a stop of its own.
            stops = run.path_stops + ([run.stop] if run.stop is not None else [])
            cancelled = run.stop is not None and run.stop.reason == CANCELLED
            summary = f"tracked {len(edits)} frame(s) from {start}" + (
                f" to {max(edits)}" if edits else ""
            )
        else:
            res = backward_blend(
                src, labels, args.to, cfg, start=start, progress=progress, cancel=interrupted
            )
            edits = res.edits
            stops = [r.stop for r in (res.forward,) if r is not None and r.stop is not None]
            cancelled = interrupted.cancelled
            for what, r in (("forward", res.forward), ("backward", res.backward)):
                _print_adjustments(r, what)
            n_blend = sum(
                1
                for v in edits.values()
                if v is not None and any(pl.source == "blended" for pl in v.paths)
            )
            summary = (
                f"blended frames {start + 1}..{args.to - 1}: {n_blend} blended, "
                f"{sum(1 for v in edits.values() if v is None)} left unlabeled"
            )
            if res.how:
                summary += f" ({res.how})"
    for stop in stops:
        if stop.reason != CANCELLED:
            _print_stop(stop)
    # No journal line: the file is written whole (atomically) under the lock, so a failed
    # write leaves the old file and nothing to replay twice.
    labels.update(edits)
    store.save()
    print(f"{summary}; wrote {args.labels}")
    if cancelled:
        print("tuilabel: interrupted; the frames tracked so far were saved", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0
