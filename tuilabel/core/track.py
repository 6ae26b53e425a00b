"""Carrying label points from frame to frame: the thesis's Algorithm 1, made robust.

The numerics are pure functions (the LK step itself is in :mod:`tuilabel.core.lk`):

* :func:`apply_boundary_rules` — the thesis's rules: the first point slides back along the
  line through the first two points to the bottom margin (eq. 2.1–2.4), the last point is
  clamped to the side along its segment (eq. 2.5–2.6), points above the horizon are dropped.
* :func:`blend_tracks` — the backward blend (eq. 2.7–2.8), matching points by identity.

:func:`propagate` and :func:`backward_blend` are the stateful loops over a frame source.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from .errors import FrameDecodeError, TrackingError
from .frames import FrameSource, ReadAhead
from .geometry import (
    REF_HORIZON,
    REF_SIZE_WH,
    arc_fractions,
    line_folds,
    point_at_fraction,
    project_to_polyline,
)
from .ground import GroundState, ground_step
from .labels import MAX_POINTS, FrameLabel, Labels, PathLabel, inside_frame
from .lk import LKResult, Patches, Pyramid, TrackConfig, lk_track_fb

__all__ = ["TrackConfig", "TrackGeometry", "propagate", "backward_blend", "blend_tracks"]

# Why tracking stopped (StopEvent.reason).
LOST = "lost"  # LK could not follow the point (status 0: no texture, or out of the image)
FB_ERROR = "fb_error"  # tracked back one frame, it did not come home
SAME_HEIGHT = "same_height"  # first and second points at the same height: readjust
NO_POINTS = "no_points"  # every point of a path left the view
KEYFRAME = "keyframe"  # reached a frame a person labeled
DECODE = "decode_error"  # the next frame failed to decode
CANCELLED = "cancelled"
END = "end_of_video"

# What the boundary rules did to keep a line inside the frame (TrackRun.held / .dropped).
HELD = "held"  # the first point stopped at the frame's side, on its segment
SIDE = "side"  # a point left by a side and went (its line cut there)
OUTSIDE = "outside"  # a point outside the frame after every rule: it went

REASON_TEXT = {
    LOST: "LK lost the point",
    FB_ERROR: "forward-backward error above threshold",
    SAME_HEIGHT: "first and second points reached the same height; readjust the points",
    NO_POINTS: "no points left in view",
    KEYFRAME: "reached a manual keyframe",
    DECODE: "frame failed to decode",
    CANCELLED: "cancelled",
    END: "end of the video",
}


@dataclass(frozen=True)
class TrackGeometry:
    """Where the boundary rules act, in source pixels (thesis: horizon 150 at 1280x720)."""

    size_wh: tuple[int, int]
    horizon: float
    bottom_margin: float
    side_margin: float

    @classmethod
    def for_size(
        cls,
        size_wh: tuple[int, int],
        horizon: float | None = None,
        config: TrackConfig | None = None,
    ) -> TrackGeometry:
        """Thesis values scaled to ``size_wh``; margins keep the LK window inside the frame
        (on the pyramid level the frame is tracked on, see ``TrackConfig.work_size``)."""
        w, h = size_wh
        config = config or TrackConfig()
        half_win = config.win_size / 2.0 * 2 ** config.work_level((int(w), int(h)))
        if horizon is None:
            horizon = REF_HORIZON * h / REF_SIZE_WH[1]
        bottom = max(half_win, (half_win + 1) * h / REF_SIZE_WH[1])
        side = max(half_win, (half_win + 1) * w / REF_SIZE_WH[0])
        return cls((int(w), int(h)), float(horizon), float(bottom), float(side))

    @property
    def y_max(self) -> float:
        return self.size_wh[1] - 1 - self.bottom_margin

    @property
    def x_min(self) -> float:
        return self.side_margin

    @property
    def x_max(self) -> float:
        return self.size_wh[0] - 1 - self.side_margin


# --------------------------------------------------------------------------- boundary rules


@dataclass(frozen=True)
class StopEvent:
    """Why and where tracking stopped."""

    frame: int  # the frame that could not be labeled
    reason: str
    path: int | None = None
    point: int | None = None  # position along the path in the last good frame
    pid: int | None = None
    detail: str = ""

    def describe(self) -> str:
        where = f"frame {self.frame}"
        if self.path is not None:
            where += f" path {self.path}"
        if self.point is not None:
            where += f" point {self.point}"
        text = REASON_TEXT.get(self.reason, self.reason)
        return f"{where}: {text}" + (f" ({self.detail})" if self.detail else "")


@dataclass(frozen=True)
class RuleResult:
    """What the boundary rules made of one path's freshly tracked points."""

    points_xy: np.ndarray
    ids: tuple[int, ...]
    failed: tuple[tuple[int, str, str], ...]  # (position, reason, detail) of unrecoverable points
    same_height: bool
    changes: tuple[tuple[int, str], ...] = ()  # (pid, HELD or SIDE): kept in the frame


def slide_to_row(p0: np.ndarray, p1: np.ndarray, y_row: float) -> np.ndarray:
    """Move ``p0`` along the line through p0 and p1 to row ``y_row`` (thesis eq. 2.1–2.4)."""
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    if dy == 0:
        return np.array([p0[0], y_row])
    # x = x1 + (y_row - y1) * dx/dy is eq. 2.3 written without the slope's division by dx,
    # so a vertical line (dx = 0) needs no special case.
    return np.array([p1[0] + (y_row - p1[1]) * dx / dy, y_row])


def clamp_to_side(p_prev: np.ndarray, p_last: np.ndarray, x_bound: float) -> np.ndarray:
    """Move ``p_last`` along its segment from p_prev to column ``x_bound`` (eq. 2.5–2.6)."""
    dx = p_last[0] - p_prev[0]
    if dx == 0:
        return np.array([x_bound, p_last[1]])
    slope = (p_last[1] - p_prev[1]) / dx
    return np.array([x_bound, p_prev[1] + slope * (x_bound - p_prev[0])])


def apply_boundary_rules(
    points_xy: np.ndarray,
    ids: Iterable[int],
    ok: np.ndarray,
    geom: TrackGeometry,
    config: TrackConfig,
    fb_error: np.ndarray | None = None,
    anchored: bool = False,
    distant: bool = False,
) -> RuleResult:
    """Apply the thesis's rules to one path's freshly tracked points.

    Order: points above the horizon are dropped; the first point below the bottom margin
    slides back along the line through the first two points; the last point beyond a side
    margin is clamped along its segment. Those three cases are recovered even where LK lost
    the point (it left the view as expected). Any other point that LK lost, or whose
    forward–backward error exceeds the threshold, is reported in ``failed``. An ``anchored``
    path's first point is slid to the bottom row from above as well as from below. A
    ``distant`` path (one that starts above the bottom margin: a trail across a clearing, a
    branch seen far off) has no first point held at the bottom, so the rule of the first two
    points at the same height (eq. 2.4) is not for it: it may run sideways; once its first
    point comes down past the bottom margin it is an ordinary path (see :func:`propagate`).
    """
    xy = np.asarray(points_xy, dtype=float).reshape(-1, 2).copy()
    ids_t = tuple(ids)
    ok = np.asarray(ok, bool).copy()
    fb = np.full(len(xy), np.nan) if fb_error is None else np.asarray(fb_error, float)
    bad_fb = (fb > config.fb_threshold) if config.fb_check else np.zeros(len(xy), bool)
    failing = ~ok | bad_fb
    keep = xy[:, 1] >= geom.horizon
    pos = np.nonzero(keep)[0]  # original positions still on the path
    xy, failing, fb, ok = xy[keep], failing[keep], fb[keep], ok[keep]
    ids_t = tuple(ids_t[i] for i in pos)

    def off_bottom(xy: np.ndarray) -> bool:
        return len(xy) >= 2 and (
            xy[0, 1] >= geom.y_max or (anchored and xy[1, 1] < xy[0, 1] < geom.y_max)
        )

    def slide_first(xy: np.ndarray) -> None:
        a, b = xy[0], xy[1]
        if anchored and len(xy) >= 3 and abs(xy[0, 1] - xy[1, 1]) < ANCHOR_MIN_DY * geom.size_wh[1]:
            a, b = xy[1], xy[2]  # the first two nearly level: their line's slope means nothing
        xy[0] = slide_to_row(a, b, geom.y_max)

    changes: list[tuple[int, str]] = []  # (pid, HELD or SIDE) for the report
    w = geom.size_wh[0]

    def take(mask: np.ndarray) -> None:
        nonlocal xy, failing, ok, fb, ids_t, pos
        xy, failing, ok, fb, pos = xy[mask], failing[mask], ok[mask], fb[mask], pos[mask]
        ids_t = tuple(i for i, k in zip(ids_t, mask, strict=True) if k)

    if off_bottom(xy):
        slide_first(xy)
        failing[0] = False
    if len(xy) >= 2 and not 0 <= xy[0, 0] <= w - 1:
        # The first point left by a side (slid along a sideways first segment, or moved
        # with the ground): it stops at the side, on its segment, or goes if it cannot.
        bound = 0.0 if xy[0, 0] < 0 else w - 1.0
        if 0 <= xy[1, 0] <= w - 1:
            xy[0] = clamp_to_side(xy[1], xy[0], bound)
            failing[0] = False
            changes.append((ids_t[0], HELD))
        else:
            changes.append((ids_t[0], SIDE))
            take(np.arange(len(xy)) > 0)
    if len(xy) >= 2 and not geom.x_min < xy[-1, 0] < geom.x_max:
        bound = geom.x_min if xy[-1, 0] <= geom.x_min else geom.x_max
        xy[-1] = clamp_to_side(xy[-2], xy[-1], bound)
        failing[-1] = False
        if xy[-1, 1] < geom.horizon:
            changes.append((ids_t[-1], SIDE))
            take(np.arange(len(xy)) < len(xy) - 1)
    for i in range(1, len(xy)):
        if 0 <= xy[i, 0] <= w - 1:
            continue
        # A point along the line left by a side (the path turns out of view): the line ends
        # there, cut at the side on the segment that leaves; the points beyond go.
        bound = 0.0 if xy[i, 0] < 0 else w - 1.0
        xy[i] = clamp_to_side(xy[i - 1], xy[i], bound)
        failing[i] = False
        cut = i + 1 if xy[i, 1] >= geom.horizon else i
        changes.extend((pid, SIDE) for pid in ids_t[cut:])
        take(np.arange(len(xy)) < cut)
        break
    failed = []
    for i in np.nonzero(failing)[0]:
        if not ok[i]:
            failed.append((int(pos[i]), LOST, ""))
        else:
            failed.append((int(pos[i]), FB_ERROR, f"{fb[i]:.2f} px > {config.fb_threshold:g}"))
    same = len(xy) >= 2 and xy[1, 1] >= xy[0, 1] - config.min_separation
    if distant and not (len(xy) and xy[0, 1] >= geom.y_max):
        same = False
    if same and config.bottom_rule == "drop" and len(xy) >= 3 and not failed:
        # The second point has come down to the bottom: it becomes the first.
        xy, ids_t = xy[1:].copy(), ids_t[1:]
        if off_bottom(xy):
            slide_first(xy)
        same = xy[1, 1] >= xy[0, 1] - config.min_separation
    return RuleResult(xy, ids_t, tuple(failed), bool(same), tuple(changes))


# --------------------------------------------------------------------------- propagation


ProgressFn = Callable[[int, int], None]
CancelFn = Callable[[], bool]


@dataclass
class TrackRun:
    """What a propagation produced: new labels by frame, and why it ended (None: ran out N)."""

    frames: dict[int, FrameLabel] = field(default_factory=dict)
    stop: StopEvent | None = None
    start: int = 0
    direction: int = 1
    #: Points dropped along the way: (frame, path, pid, reason): lost on a backward pass,
    #: or gone by a side of the frame (SIDE, OUTSIDE) on either.
    dropped: list[tuple[int, int, int, str]] = field(default_factory=list)
    #: First points stopped at the frame's side by the boundary rules: (frame, path, pid).
    held: list[tuple[int, int, int]] = field(default_factory=list)
    #: Paths that ended while others went on (lost, same height, no points left): each
    #: path's stop, in frame order; the frames after it hold that path empty (its place kept).
    path_stops: list[StopEvent] = field(default_factory=list)
    #: Each point's last frame-to-frame motion, keyed (path, pid): pass it to the next
    #: propagate() that continues from ``last_frame`` so that it starts predicted.
    velocity: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)

    def held_spans(self) -> list[tuple[int, int, int, int]]:
        """:attr:`held` as (path, pid, first frame, last frame) runs of consecutive frames."""
        out: list[list[int]] = []
        for f, p, pid in sorted(self.held, key=lambda h: (h[1], h[2], h[0])):
            if out and out[-1][:2] == [p, pid] and f == out[-1][3] + 1:
                out[-1][3] = f
            else:
                out.append([p, pid, f, f])
        return [(p, pid, a, b) for p, pid, a, b in out]

    def ran_through(self, n_frames: int) -> bool:
        """Whether the run tracked all its ``n_frames`` with nothing stopping it or any of
        its paths (what lets the labeler's keep_tracking go on from its end)."""
        return self.stop is None and not self.path_stops and len(self.frames) >= n_frames

    @property
    def last_frame(self) -> int:
        return (
            max(self.frames)
            if self.direction > 0 and self.frames
            else (min(self.frames) if self.frames else self.start)
        )


def _anchor_geometry(geom: TrackGeometry, config: TrackConfig) -> TrackGeometry:
    """The geometry a run of ``config`` tracks with: its ``y_max`` is the row first points
    are held on."""
    if config.method == "ground":
        # Moved by the ground's motion, the first point needs no window of its own: let it
        # go down to the bottom row, then cut the line there (an interpolation, not the
        # thesis's extrapolation along the first two points).
        return replace(geom, bottom_margin=0.0)
    return geom


@dataclass
class _Step:
    """One tracker step's answer: the points at the frame reached (``skipped`` frames past
    the one asked for, when a bad frame was jumped over), with each one's LK status and
    forward-backward error, and what the next step carries over."""

    xy: np.ndarray
    ok: np.ndarray
    fb: np.ndarray
    pyramid: Pyramid  # the frame reached
    skipped: int = 0
    lk: LKResult | None = None  # the point tracker's step (its patches and prediction error)
    ground: GroundState | None = None  # the ground tracker's features
    lost: str | None = None  # the ground tracker lost the ground: why (nothing else is set)
    #: The points the step started from, and their keys (set by :meth:`_Tracker.step`).
    start_xy: np.ndarray | None = None
    start_keys: tuple[tuple[int, int], ...] = ()


def _points_step(prev, nxt, xy, vel, reuse, config, pred_err) -> _Step:
    """The point tracker: each point by its own LK window, checked forward-backward."""
    fast = vel is not None and pred_err < config.fast_error
    lk = lk_track_fb(prev, nxt, xy, config, vel, reuse, fast)
    return _Step(lk.next_xy, lk.ok, lk.fb_error, nxt, lk=lk)


def _ground_step(prev, nxt, xy, vel, ground, config, horizon, reacquire) -> _Step:
    """The robust tracker: the points moved with the ground (:mod:`.ground`); where the
    ground is lost at this frame (glare, blur), ``reacquire()`` tries the frames after it."""
    gs = ground_step(prev, nxt, xy, vel, ground, config, horizon)
    skipped = 0
    if not gs.ok:
        found = reacquire()
        if found is None:
            return _Step(xy, np.zeros(len(xy), bool), np.zeros(len(xy)), nxt, lost=gs.detail)
        skipped, nxt, gs = found
    n = len(xy)
    return _Step(gs.next_xy, np.ones(n, bool), np.zeros(n), nxt, skipped, ground=gs.state)


@dataclass
class _Lines:
    """The paths a run carries from frame to frame, and what each step hands the next."""

    paths: list[tuple[np.ndarray, tuple[int, ...]]]
    anchored: list[bool]  # the first point is held on the bottom row
    distant: list[bool]  # starts above the bottom (a distant path), until it comes down
    #: The last step's points (path, pid), their displacement (the next LK start) and
    #: the patches cut around them in the last frame.
    keys: tuple[tuple[int, int], ...] = ()
    vel: np.ndarray | None = None
    carried: Patches | None = None
    pred_err: float = np.inf  # the worst prediction error of the last step
    ground: GroundState | None = None  # the ground features (method "ground")
    #: The caller's velocities by (path, pid), for the first step only (then None).
    given: dict[tuple[int, int], np.ndarray] | None = None

    @classmethod
    def of(cls, label: FrameLabel, geom: TrackGeometry, config: TrackConfig) -> _Lines:
        paths = [(p.xy, p.ids) for p in label.paths]
        low = geom.y_max - ANCHOR_TOLERANCE
        return cls(
            paths,
            [config.anchor_bottom and len(xy) >= 2 and xy[0, 1] >= low for xy, _ in paths],
            [len(xy) > 0 and xy[0, 1] < low for xy, _ in paths],
        )

    def points(self) -> tuple[np.ndarray, tuple[tuple[int, int], ...]]:
        """Every path's points in one array, and their keys (path, pid)."""
        paths = self.paths
        xy = paths[0][0] if len(paths) == 1 else np.concatenate([xy for xy, _ in paths])
        return xy, tuple((p, pid) for p, (_, ids) in enumerate(paths) for pid in ids)

    def split(self, xy: np.ndarray) -> list[tuple[np.ndarray, tuple[int, ...]]]:
        """``xy`` (every path's points, as :meth:`points` orders them) cut into paths."""
        out, at = [], 0
        for p, ids in self.paths:
            out.append((xy[at : at + len(p)], ids))
            at += len(p)
        return out


def _stop_before(f: int, source: FrameSource, stop_set: set[int], cancel) -> StopEvent | None:
    """Why a run does not go on to frame ``f``, if it does not."""
    if cancel is not None and cancel():
        return StopEvent(f, CANCELLED)
    if not 0 <= f < source.info.frame_count:
        return StopEvent(f, END)
    if f in stop_set:
        return StopEvent(f, KEYFRAME)
    return None


def propagate(
    source: FrameSource,
    start: int,
    label: FrameLabel,
    n_frames: int,
    config: TrackConfig | None = None,
    geom: TrackGeometry | None = None,
    *,
    direction: int = 1,
    stop_at: Iterable[int] = (),
    drop_lost: bool = False,
    velocity: dict[tuple[int, int], np.ndarray] | None = None,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> TrackRun:
    """Track ``label`` (the points at frame ``start``) over up to ``n_frames`` frames.

    ``direction`` is +1 (forwards) or -1 (backwards). The run stops at the first frame where
    a point is lost (LK status or forward–backward error), where the first two points of a
    path reach the same height, before any frame in ``stop_at``, at the end of the video, or
    when ``cancel()`` turns true. With ``drop_lost`` (the backward pass) a lost point is
    dropped instead and the run goes on while any point is left. The frame where the run
    stopped is not labeled; ``TrackRun.stop`` says why. ``velocity`` (by (path, pid), as a
    run leaves it in ``TrackRun.velocity``) predicts the first step.

    This is the loop: each step is :meth:`_Tracker.step` (the tracker's own, on the frames'
    pyramids), then :func:`_commit` (the boundary rules, the frame labeled).
    """
    config = config or TrackConfig()
    geom = geom or TrackGeometry.for_size(source.info.size_wh, config=config)
    if direction not in (1, -1):
        raise TrackingError(f"direction must be 1 or -1, got {direction}")
    if not label.paths or all(len(p) == 0 for p in label.paths):
        raise TrackingError(f"frame {start} has no points to track")
    geom = _anchor_geometry(geom, config)
    run = TrackRun(start=start, direction=direction)
    lines = _Lines.of(label, geom, config)
    lines.given = velocity
    # A big frame is tracked on a coarser level of its pyramid (points there / scale).
    level = config.work_level(source.info.size_wh)
    tracker = _Tracker(source, config, level, geom.horizon / 2.0**level, direction, set(stop_at))
    widths = [p.width for p in label.paths]
    total = max(0, int(n_frames))
    # Decodes frames f + 1 and f + 2 while frame f is tracked (none past the run's last).
    frames = ReadAhead(source, last=start + direction * total, level=level)
    try:
        try:
            then = start + direction if total else None
            prev_pyr = Pyramid(frames.gray(start, then), config.max_level)
        except FrameDecodeError as e:
            raise TrackingError(f"cannot track from frame {start}: {e}") from None
        step = 0
        while step < total:
            step += 1
            f = start + direction * step
            if progress is not None:
                progress(step - 1, total)
            if (stop := _stop_before(f, source, tracker.stop_set, cancel)) is not None:
                run.stop = stop
                break
            try:
                then = f + direction if step < total else None
                next_pyr = Pyramid(frames.gray(f, then), config.max_level)
            except FrameDecodeError as e:
                run.stop = StopEvent(f, DECODE, detail=str(e))
                break
            res = tracker.step(prev_pyr, next_pyr, lines, f, room=min(MAX_SKIP, total - step))
            if isinstance(res, StopEvent):
                run.stop = res
                break
            step += res.skipped
            if stop := _commit(lines, res, f, direction, geom, config, drop_lost, run, widths):
                run.stop = stop
                break
            prev_pyr = res.pyramid
    finally:
        frames.close()
    if progress is not None:
        progress(total if run.stop is None else len(run.frames), total)
    if lines.vel is not None:
        run.velocity = dict(zip(lines.keys, lines.vel, strict=True))
    return run


@dataclass(frozen=True)
class _Tracker:
    """What each step of a run shares: the video, the tracker, the pyramid level it works
    on (points there are source pixels / 2**level), the horizon on that level."""

    source: FrameSource
    config: TrackConfig
    level: int
    horizon: float
    direction: int
    stop_set: set[int]

    def step(self, prev_pyr, next_pyr, lines: _Lines, f: int, room: int) -> _Step | StopEvent:
        """The lines' points tracked from the last frame to frame ``f`` by this run's tracker
        (the ground's motion, or each point's own LK), in source pixels; the robust tracker
        may jump over up to ``room`` bad frames. Where it loses the ground, the stop (every
        path with it)."""
        xy, keys = lines.points()
        if keys != lines.keys:  # points were dropped (or this is the first step): realign
            vel, reuse = _realign(keys, lines.keys, lines.vel, lines.given, lines.carried)
        else:
            vel, reuse = lines.vel, lines.carried
        scale, config = 2.0**self.level, self.config
        wxy, wvel = (
            (xy, vel) if self.level == 0 else (xy / scale, None if vel is None else vel / scale)
        )
        if config.method == "ground":
            again = partial(
                _reacquire, self.source, prev_pyr, wxy, wvel, config, self.horizon, self.level,
                f, self.direction, max_skip=room, stop_set=self.stop_set,
            )  # fmt: skip
            res = _ground_step(
                prev_pyr, next_pyr, wxy, wvel, lines.ground, config, self.horizon, again
            )
            if res.lost is not None:
                p0 = next(i for i, (p, _) in enumerate(lines.paths) if len(p))
                return StopEvent(f, LOST, p0, 0, lines.paths[p0][1][0], res.lost)
        else:
            res = _points_step(prev_pyr, next_pyr, wxy, wvel, reuse, config, lines.pred_err)
        if self.level:
            res.xy = res.xy * scale  # back to source pixels
        res.start_xy, res.start_keys = xy, keys
        return res


def _commit(
    lines: _Lines,
    res: _Step,
    f: int,
    direction: int,
    geom: TrackGeometry,
    config: TrackConfig,
    drop_lost: bool,
    run: TrackRun,
    widths: list,
) -> StopEvent | None:
    """A step's points into the run: the frames it jumped over interpolated, the boundary
    rules at the frame it reached (``f`` plus the frames jumped), that frame labeled and
    what the next step carries over kept in ``lines``; the stop, when no path is left."""
    xy, keys = res.start_xy, res.start_keys
    for s in range(res.skipped):  # the frames jumped over (a bad frame), interpolated
        mid = xy + (s + 1) / (res.skipped + 1) * (res.xy - xy)
        run.frames[f + direction * s] = _tracked_frame(lines.split(mid), widths)
    f += direction * res.skipped
    if config.method == "ground":
        lines.ground = res.ground
    new_paths, ended = _apply_rules(lines, res, f, geom, config, drop_lost, run)
    if not any(len(p) for p, _ in new_paths):
        run.path_stops.extend(ended[1:])
        return ended[0]  # nothing left to track
    run.path_stops.extend(ended)
    lines.paths, lines.keys, lines.given = new_paths, keys, None
    lines.vel = (res.xy - xy) / (res.skipped + 1)  # per frame, frames jumped too
    lk = res.lk
    lines.carried = lk.next_patches if lk is not None else None
    pred = lk.pred_error if lk is not None else None
    lines.pred_err = float(pred.max()) if pred is not None else np.inf
    run.frames[f] = _tracked_frame(lines.paths, widths)
    return None


def _apply_rules(
    lines: _Lines,
    res: _Step,
    f: int,
    geom: TrackGeometry,
    config: TrackConfig,
    drop_lost: bool,
    run: TrackRun,
) -> tuple[list[tuple[np.ndarray, tuple[int, ...]]], list[StopEvent]]:
    """The boundary rules on each path's tracked points at frame ``f``: the paths as they
    go on (an ended one empty, in its place) and the paths that end here. What the rules
    held or dropped goes into ``run``; a path that came down to the bottom row becomes an
    ordinary one in ``lines``."""
    new_paths: list[tuple[np.ndarray, tuple[int, ...]]] = []
    ended: list[StopEvent] = []
    at = 0
    for p_idx, (xy, ids) in enumerate(lines.paths):
        sl = slice(at, at + len(xy))
        at += len(xy)
        if len(xy) == 0:  # ended earlier (or empty at the start): keeps its place
            new_paths.append((xy, ids))
            continue
        end = None
        res_p = apply_boundary_rules(
            res.xy[sl], ids, res.ok[sl], geom, config, res.fb[sl],
            lines.anchored[p_idx], lines.distant[p_idx],
        )  # fmt: skip
        r_xy, r_ids = res_p.points_xy, res_p.ids
        for pid, what in res_p.changes:
            if what == HELD:
                run.held.append((f, p_idx, pid))
            else:
                run.dropped.append((f, p_idx, pid, what))
        if res_p.failed:
            if drop_lost:
                lost_pos = {pos for pos, _, _ in res_p.failed}
                keep_mask = [ids.index(i) not in lost_pos for i in r_ids]
                for pos, reason, _ in res_p.failed:
                    run.dropped.append((f, p_idx, ids[pos], reason))
                r_xy = r_xy[np.array(keep_mask, bool)] if len(r_xy) else r_xy
                r_ids = tuple(i for i, k in zip(r_ids, keep_mask, strict=True) if k)
            else:
                pos, reason, detail = res_p.failed[0]
                end = StopEvent(f, reason, p_idx, pos, ids[pos], detail)
        if end is None and res_p.same_height and not drop_lost:
            end = StopEvent(f, SAME_HEIGHT, p_idx, 1, r_ids[1])
        if end is None:
            if (
                drop_lost
                and lines.anchored[p_idx]
                and len(r_xy) >= 2
                and r_xy[0, 1] - r_xy[1, 1] > ANCHOR_MAX_SPAN * geom.size_wh[1]
            ):
                # Tracked backwards, the ground near the bottom was behind the camera at
                # the keyframe: the anchor is only an extrapolation along an ever longer
                # first segment. Past this span it is dropped (a blend keeps the forward
                # track's).
                run.dropped.append((f, p_idx, r_ids[0], "anchor"))
                r_xy, r_ids = r_xy[1:], r_ids[1:]
                lines.anchored[p_idx] = False
            inside = inside_frame(r_xy, geom.size_wh)
            if not inside.all():
                # Whatever the rules made of it, a point the reader would refuse is not kept.
                run.dropped.extend(
                    (f, p_idx, pid, OUTSIDE) for pid, k in zip(r_ids, inside, strict=True) if not k
                )
                r_xy = r_xy[inside]
                r_ids = tuple(i for i, k in zip(r_ids, inside, strict=True) if k)
            if len(r_xy) == 0:
                end = StopEvent(f, NO_POINTS, p_idx)
        if end is not None:
            # This path ends here; the others go on (their frame is labeled).
            ended.append(end)
            new_paths.append((np.zeros((0, 2)), ()))
            continue
        if lines.distant[p_idx] and r_xy[0, 1] >= geom.y_max - ANCHOR_TOLERANCE:
            # Come down to the bottom: an ordinary path from here on.
            lines.distant[p_idx] = False
            lines.anchored[p_idx] = config.anchor_bottom and len(r_xy) >= 2
        new_paths.append((r_xy, r_ids))
    return new_paths, ended


def _tracked_frame(paths, widths) -> FrameLabel:
    """A tracked frame's label: each path in its place (an ended one empty, so that the
    paths after it keep their numbers). Some path always has points here."""
    label = FrameLabel.placed(
        PathLabel(tuple(map(tuple, xy.tolist())), ids, "tracked", w)
        for (xy, ids), w in zip(paths, widths, strict=True)
    )
    assert label is not None
    return label


ANCHOR_TOLERANCE = 2.0  # px above the bottom row where a first point counts as on it
ANCHOR_MIN_DY = 0.015  # of the height: an anchor slides along points 1-2 when 0-1 are level
ANCHOR_MAX_SPAN = 0.3  # of the height: a backward pass drops an anchor extrapolated further
MAX_SKIP = 3  # frames the robust tracker may jump over to re-acquire the ground


def _reacquire(
    source, prev_pyr, all_xy, vel, config, horizon, level, f, direction, max_skip, stop_set
):
    """Try the ground motion from the last good frame straight to 1..max_skip frames past
    ``f`` (points, velocities and horizon on pyramid ``level``); returns (frames skipped,
    that frame's pyramid, the step) or None."""
    for skip in range(1, max_skip + 1):
        g = f + direction * skip
        if not 0 <= g < source.info.frame_count or any(
            f + direction * s in stop_set for s in range(skip + 1)
        ):
            return None
        try:
            pyr = Pyramid(source.gray_reduced(g, level), config.max_level)
        except FrameDecodeError:
            continue
        v = None if vel is None else vel * (skip + 1)
        gs = ground_step(prev_pyr, pyr, all_xy, v, None, config, horizon)
        if gs.ok:
            return skip, pyr, gs
    return None


def _realign(
    keys: tuple[tuple[int, int], ...],
    last_keys: tuple[tuple[int, int], ...],
    last_vel: np.ndarray | None,
    velocity: dict[tuple[int, int], np.ndarray] | None,
    carried: Patches | None,
) -> tuple[np.ndarray | None, Patches | None]:
    """The velocities and reusable patches for ``keys`` after the set of points changed.

    On the first step they come from the caller's ``velocity`` dict (no patches yet); later
    from the last step's, by key. A point with no velocity starts unpredicted (all do then).
    """
    if velocity:
        if not all(k in velocity for k in keys):
            return None, None
        return np.array([velocity[k] for k in keys], float), None
    if last_vel is None:
        return None, None
    index = {k: i for i, k in enumerate(last_keys)}
    if not all(k in index for k in keys):
        return None, None
    idx = np.array([index[k] for k in keys])
    return last_vel[idx], carried.take(idx) if carried is not None else None


# --------------------------------------------------------------------------- blending


def blend_weights(f: int, j: int, k: int) -> tuple[float, float]:
    """(forward weight, backward weight) at frame f between keyframes j < f < k (eq. 2.8).

    The backward track (from the newer keyframe k) weighs (f - j)/(k - j).
    """
    if not j < k:
        raise ValueError(f"blend needs j < k, got j={j}, k={k}")
    wb = (f - j) / (k - j)
    return 1.0 - wb, wb


BY_ID = "by point id"  # eq. 2.7: each point blended with the same point of the other track
BY_ARC = "by arc length"  # the two lines blended as lines, point i at its arc fraction
#: Blended as lines from one track's first point on the bottom row, the other's stopping
#: short of it (see :func:`blend_path`).
BY_ARC_HELD = "by arc length from the bottom row"


def blend_paths(
    fwd: PathLabel | None, bwd: PathLabel | None, wf: float, wb: float
) -> PathLabel | None:
    """Blend two tracks of one path (eq. 2.7); see :func:`blend_path` for how."""
    return blend_path(fwd, bwd, wf, wb)[0]


def blend_path(
    fwd: PathLabel | None,
    bwd: PathLabel | None,
    wf: float,
    wb: float,
    by_id: bool | None = None,
    bottom: float | None = None,
) -> tuple[PathLabel | None, str]:
    """Blend two tracks of one path; returns the line and how (:data:`BY_ID`, :data:`BY_ARC`,
    :data:`BY_ARC_HELD`, or "" when only one track is there).

    When the two lines share points (two ids or more, in the same order), points are
    matched by id (eq. 2.7): a point only in the forward track
    (deleted at the newer keyframe) keeps its forward position; a point only in the backward
    track (added there) takes its backward one; order follows the backward track,
    forward-only points staying after their forward predecessor; past ten points, those only
    the backward track carried are left out first. Otherwise (the keyframe laid a new line,
    or matching by id would fold back a line that folded in neither track) the lines are
    blended as lines: the backward line's points (and ids) each with the forward line's
    point at the same fraction of its arc length, so the result is one line, in order.
    ``by_id`` decides instead of the two tracks' ids (a blend decides once, from its two
    keyframes: a pass that dropped points does not make a line "new").
    ``bottom``: the row first points are held on. Blended as lines, a line that starts there
    lends its first point to the other when that one stops short of it (a backward pass
    drops an anchor carried too far), so the blend still starts there, as matching by id
    keeps a point only one track has.
    """
    if fwd is None and bwd is None:
        return None, ""
    if fwd is None:
        return bwd.with_source("tracked"), ""
    if bwd is None:
        return fwd.with_source("tracked"), ""
    width = bwd.width if bwd.width is not None else fwd.width
    if (_match_by_id(fwd, bwd) if by_id is None else by_id) and set(fwd.ids) & set(bwd.ids):
        out = _blend_by_id(fwd, bwd, wf, wb, width)
        # A trail may wind back on itself; only a fold the matching made is refused.
        if not line_folds(out.xy) or line_folds(fwd.xy) or line_folds(bwd.xy):
            return out, BY_ID
    mode = BY_ARC
    if bottom is not None:
        lent_f, lent_b = _lend_anchor(fwd, bwd, bottom), _lend_anchor(bwd, fwd, bottom)
        if lent_f is not fwd or lent_b is not bwd:
            fwd, bwd, mode = lent_f, lent_b, BY_ARC_HELD
    pf = point_at_fraction(fwd.xy, arc_fractions(bwd.xy))
    pts = wf * pf + wb * bwd.xy
    return PathLabel(tuple(map(tuple, pts.tolist())), bwd.ids, "blended", width), mode


def _lend_anchor(line: PathLabel, other: PathLabel, bottom: float) -> PathLabel:
    """``line`` with ``other``'s first point put before its own where ``other`` starts on
    the ``bottom`` row and ``line`` short of it (and there is room, and no id clash)."""
    on = other.points[0][1] >= bottom - ANCHOR_TOLERANCE
    short = line.points[0][1] < bottom - ANCHOR_TOLERANCE
    if not (on and short) or len(line) >= MAX_POINTS or other.ids[0] in line.ids:
        return line
    return PathLabel(
        (other.points[0],) + line.points, (other.ids[0],) + line.ids, line.source, line.width
    )


def _match_by_id(fwd: PathLabel, bwd: PathLabel) -> bool:
    f_ids = set(fwd.ids)
    shared = [pid for pid in bwd.ids if pid in f_ids]
    if len(shared) < min(2, len(fwd), len(bwd)):
        return False
    in_fwd = [pid for pid in fwd.ids if pid in set(shared)]
    return in_fwd == shared


def _blend_by_id(
    fwd: PathLabel, bwd: PathLabel, wf: float, wb: float, width: float | None
) -> PathLabel:
    f_pos = dict(zip(fwd.ids, fwd.points, strict=True))
    b_pos = dict(zip(bwd.ids, bwd.points, strict=True))
    order = list(bwd.ids)
    for i, pid in enumerate(fwd.ids):
        if pid in b_pos:
            continue
        before = [q for q in fwd.ids[:i] if q in order]
        order.insert(order.index(before[-1]) + 1 if before else 0, pid)
    if len(order) > MAX_POINTS:
        # Keep the points both tracks know, then the forward track's (tracked the shorter
        # way from where a person put them), then those carried back from the new keyframe.
        rank = {
            pid: (0 if pid in f_pos and pid in b_pos else 1 if pid in f_pos else 2) for pid in order
        }
        keep = set(sorted(order, key=lambda pid: rank[pid])[:MAX_POINTS])
        order = [pid for pid in order if pid in keep]
    pts = []
    for pid in order:
        if pid in f_pos and pid in b_pos:
            (xf, yf), (xb, yb) = f_pos[pid], b_pos[pid]
            pts.append((wf * xf + wb * xb, wf * yf + wb * yb))
        else:
            pts.append(f_pos.get(pid) or b_pos[pid])
    return PathLabel(tuple(pts), tuple(order), "blended", width)


def blend_tracks(
    forward: dict[int, FrameLabel],
    backward: dict[int, FrameLabel],
    j: int,
    k: int,
    how: dict[str, int] | None = None,
    by_id: list[bool] | None = None,
    since: dict[int, int] | None = None,
    bottom: float | None = None,
) -> dict[int, FrameLabel | None]:
    """The labels of frames j+1 .. k-1 from a forward track (from j) and a backward one (from k).

    Where only one track reached a frame it is used alone; where neither did, the frame is
    cleared (None), so that the gap shows. ``how``, when given, counts the paths blended
    :data:`BY_ID`, :data:`BY_ARC` and :data:`BY_ARC_HELD`; ``by_id`` (per path) is passed to
    :func:`blend_path`.
    ``since`` (path -> frame s, see :func:`backward_astray`): that path's backward track is
    not used at s and before, and its weight grows from 0 at s to 1 at k instead of from j.
    ``bottom``: the row first points are held on (see :func:`blend_path`).
    """
    out: dict[int, FrameLabel | None] = {}
    for f in range(j + 1, k):
        fl, bl = forward.get(f), backward.get(f)
        n = max(len(fl.paths) if fl else 0, len(bl.paths) if bl else 0)
        paths = []
        for p in range(n):
            fp = fl.paths[p] if fl and p < len(fl.paths) and len(fl.paths[p]) else None
            bp = bl.paths[p] if bl and p < len(bl.paths) and len(bl.paths[p]) else None
            mode_p = by_id[p] if by_id is not None and p < len(by_id) else None
            s = j if since is None or since.get(p) is None else since[p]
            if f <= s and fp is not None:
                bp = None  # the backward track went astray by here: the forward one alone
            wf, wb = blend_weights(f, s, k) if f > s else (1.0, 0.0)
            merged, mode = blend_path(fp, bp, wf, wb, mode_p, bottom)
            if how is not None and mode:
                how[mode] = how.get(mode, 0) + 1
            paths.append(merged)  # None: neither track carried it here; its place is kept
        out[f] = FrameLabel.placed(paths)
    return out


@dataclass
class BlendResult:
    """The edits a backward blend makes, and what its two passes met."""

    edits: dict[int, FrameLabel | None]
    j: int | None
    k: int
    forward: TrackRun | None = None
    backward: TrackRun | None = None
    how: str = ""  # what was blended and how, for the printed summary
    #: paths whose backward track went astray: path -> (frame, px apart), see backward_astray
    astray: dict[int, tuple[int, float]] = field(default_factory=dict)


def backward_blend(
    source: FrameSource,
    labels: Labels,
    k: int,
    config: TrackConfig | None = None,
    geom: TrackGeometry | None = None,
    *,
    start: int | None = None,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> BlendResult:
    """Blend between keyframe ``k`` and the keyframe j before it (or ``start``, a labeled
    frame before k: a tracked frame the person wants the blend to begin at).

    Runs the forward pass from j and the backward pass from k over the frames between, and
    blends them (eq. 2.7–2.8). Returns no edits when k has no earlier keyframe or they are
    adjacent. A cancelled run returns no edits either, so nothing half-done is committed.
    """
    if k not in labels or not labels[k].is_keyframe:
        raise TrackingError(f"frame {k} is not a manual keyframe")
    config = config or TrackConfig()
    geom = geom or TrackGeometry.for_size(source.info.size_wh, config=config)
    j = labels.previous_keyframe(k) if start is None else start
    if j is not None and j not in labels:
        raise TrackingError(f"frame {j} has no points to blend from")
    if j is None or k - j < 2:
        return BlendResult({}, j, k)
    n = k - j - 1

    def part(offset: int) -> ProgressFn | None:
        if progress is None:
            return None
        return lambda done, total: progress(offset + done, 2 * n)

    fwd = propagate(source, j, labels[j], n, config, geom, progress=part(0), cancel=cancel)
    if fwd.stop is not None and fwd.stop.reason == CANCELLED:
        return BlendResult({}, j, k, fwd)
    bwd = propagate(
        source,
        k,
        labels[k],
        n,
        config,
        geom,
        direction=-1,
        drop_lost=True,
        progress=part(n),
        cancel=cancel,
    )
    if bwd.stop is not None and bwd.stop.reason == CANCELLED:
        return BlendResult({}, j, k, fwd, bwd)
    how: dict[str, int] = {}
    # Matched by id or as lines: decided per path by the two keyframes' own lines.
    by_id = [_match_by_id(a, b) for a, b in zip(labels[j].paths, labels[k].paths, strict=False)]
    height = source.info.size_wh[1]
    astray = backward_astray(fwd.frames, bwd.frames, j, k, height)
    bottom = _anchor_geometry(geom, config).y_max  # the row both passes held first points on
    edits = blend_tracks(
        fwd.frames,
        bwd.frames,
        j,
        k,
        how,
        by_id,
        {p: f for p, (f, _) in astray.items()},
        bottom,
    )
    text = blend_how(how, labels[j], labels[k], j, k)
    for p, (f, gap) in sorted(astray.items()):
        name = f"path {p}'s" if len(labels[k].paths) > 1 else "the"
        text += (
            f"{'; ' if text else ''}{name} backward track left the forward one by {gap:.0f} px at "
            f"frame {f}: frames {j + 1}..{f} keep the forward track"
        )
    return BlendResult(edits, j, k, fwd, bwd, text, astray)


ASTRAY_SLACK = 0.02  # of the frame height: drift a track may add to the correction made at k
ASTRAY_FACTOR = 2.0  # times the correction made at k


def backward_astray(
    forward: dict[int, FrameLabel],
    backward: dict[int, FrameLabel],
    j: int,
    k: int,
    height: int,
) -> dict[int, tuple[int, float]]:
    """Where a path's backward track went astray: {path: (frame, how far apart, px)}.

    The forward track reached k - 1 off by about the correction the person made at k (the
    two tracks' distance there, D); going back towards j the two should close in, as the
    blend assumes. Where they are instead more than ASTRAY_FACTOR·D + ASTRAY_SLACK·height
    apart, the backward track (not looked at by anyone, unlike the forward one the person
    reviewed before correcting k) has lost the path: through tall grass, say, or a stretch
    the keyframe's points had not yet come into view in. The first such frame, going back.
    """
    out: dict[int, tuple[int, float]] = {}
    last_f, last_b = forward.get(k - 1), backward.get(k - 1)
    if last_f is None or last_b is None:
        return out
    for p in range(min(len(last_f.paths), len(last_b.paths))):
        d_k = _lines_apart(last_f.paths[p].xy, last_b.paths[p].xy)
        limit = ASTRAY_FACTOR * d_k + ASTRAY_SLACK * height
        for f in range(k - 2, j, -1):
            fl, bl = forward.get(f), backward.get(f)
            if fl is None or bl is None or p >= len(fl.paths) or p >= len(bl.paths):
                continue
            gap = _lines_apart(fl.paths[p].xy, bl.paths[p].xy)
            if gap > limit:
                out[p] = (f, gap)
                break
    return out


def _lines_apart(a: np.ndarray, b: np.ndarray) -> float:
    """How far apart two lines are where both reach: the largest distance from a point of
    either to the other line, over the points within the other's span of rows (a line that
    goes on further up, or down, is not apart for that)."""
    worst = 0.0
    for u, v in ((a, b), (b, a)):
        if len(u) == 0 or len(v) < 2:
            continue
        lo, hi = v[:, 1].min(), v[:, 1].max()
        inside = u[(u[:, 1] >= lo) & (u[:, 1] <= hi)]
        if len(inside):
            worst = max(worst, float(project_to_polyline(inside, v).distance.max()))
    return worst


def blend_how(how: dict[str, int], at_j: FrameLabel, at_k: FrameLabel, j: int, k: int) -> str:
    """The printed words for what a blend did, e.g. "lines blended by arc length: keyframe
    180's line shares 0 of 10 point ids with frame 100's"."""
    if not how:
        return ""
    parts = [f"{n} line(s) {mode}" for mode, n in sorted(how.items())]
    text = ", ".join(parts)
    if BY_ARC in how or BY_ARC_HELD in how:
        shares = []
        for p, (a, b) in enumerate(zip(at_j.paths, at_k.paths, strict=False)):
            n = len(set(a.ids) & set(b.ids))
            shares.append(
                f"path {p}: {n} of {len(b)}" if len(at_k.paths) > 1 else f"{n} of {len(b)}"
            )
        text += f"; keyframe {k}'s line shares {', '.join(shares)} point ids with frame {j}'s"
    return text
