"""A simulated annotator: labels a walk through the same core calls the labeler's keys make.

It lays a line on the truth with the extend key (``e``: each point lands where the line
probably goes and is nudged onto the trail, with a person's placement noise), tracks forward N
frames (``t``), reviews the tracked frames (``r`` plays them back; ``p`` stops the playback a
reaction time late and the labeler goes back by its ``stop_rewind``, ``,`` or ``.`` steps to
the first frame that drifted), and where the drawn line drifts from the truth by
more than its tolerance (a point off the trail, or a segment cutting a bend), stops short of
the trail's end, or tracking stopped, it corrects that frame as a new keyframe: it grabs and
moves the points that drifted (so their identities are kept), inserts points where a segment
cuts a bend (``m``), extends the line to the trail's end (``e``), and the backward blend runs.

It counts what a person would have had to do: keyframes, points moved, and every key under
the default keymap, cursor steps one by one (ctrl+arrows five cells, arrows one cell, shift
one pixel, the last only where a cell step would leave the point more than
``Habits.fine_px`` from the aim), tab presses to reach a point included. (Its plans, which
way to move a point and whether to shift a line, weigh moves to the pixel: planned with
``fine_px`` too, the real walks took 0.24 more keyframes per 100 frames [+0.05, +0.45].)
The keys of each keyframe are logged (``SimulatedAnnotator.edits``), and a test replays
them in a labeling session to the same points, so the figures are keys a person could press.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.frames import FrameSource
from ..core.geometry import (
    PathShape,
    extend_line,
    frame_polygon,
    project_to_polyline,
)
from ..core.labels import EMPTY_PATH, MAX_POINTS, FrameLabel, Labels, PathLabel
from ..core.lk import TrackConfig
from ..core.track import backward_blend, propagate
from .timemodel import AVERAGE, R_REACTION, Operators, TimeEstimate, estimate

#: The labeler's cursor steps: one cell (source px per column of the frame view, which is
#: FRAME_COLUMNS wide beside the loupe in a 160x45 terminal: 10 px at 1280 wide, as the
#: labeler rounds it; a test checks it against the app), ctrl+arrows five cells.
FRAME_COLUMNS = 126
JUMP_CELLS = 5
MIN_STEP_PX = 20.0  # the shortest segment a person draws
SKIP_FRAMES = 10  # the labeler's '>' and '<'
START_ROW = 0.8  # the labeler's cursor starts at mid-width, this far down the frame


@dataclass(frozen=True)
class Habits:
    """How one simulated person works."""

    seed: int = 0
    points: int = 10  # the most points they put on a path (the thesis: up to ten)
    noise_px: float = 2.0  # placement noise (standard deviation, source px)
    tolerance_px: float = 10.0  # drift that makes them correct a frame
    track_frames: int = 30  # N of the 't' key
    blend: bool = True  # backward blend on commit ('b')
    coverage_px: float = 60.0  # re-label when the path stops this far short of either trail end
    min_points: int = 3  # correct a frame when fewer points are left
    #: The fewest points they leave on a keyframe's line: where it has fewer, they insert
    #: ('m') in its longest segment (0: only where a segment cuts a bend). The person of
    #: issue 9 lays ten points on each keyframe; one who mends only what drifted leaves a
    #: line of three that loses a point at the bottom within a few dozen frames.
    lay_points: int = 0
    #: The labeler's playback speed while reviewing ('-' / '=' set it; 1: the video's own,
    #: the labeler's default). Faster costs more than it saves at a reaction of 0.24 s: the
    #: stop comes more frames late, and further from where the rewind lands (on the real
    #: walks 2x costs 0.006 s a frame more than 1x [+0.002, +0.010], 1.5x 0.002 more).
    review_speed: float = 1.0
    #: The review starts by itself when 't' is done (the labeler's review_after_track);
    #: False: 'r' starts it.
    review_after_track: bool = True
    #: Correct the frame where 'p' stopped the review (the backward blend mends the frames
    #: before it) when that frame needs mending too; False: step back (',') to the first
    #: frame that does. On the real walks it saves 0.033 s a frame (the steps back), but on
    #: the rendered walks it costs IoU (fork -0.005, paired over six seeds): the blend
    #: assumes drift that grows steadily, and a jolt's is sudden. So not by default.
    correct_where_stopped: bool = False
    #: Shift a drifted line (or its part from a grabbed point on) across with '{' / '}'
    #: where that costs less time than moving its points one by one.
    shift_lines: bool = True
    #: The labeler's keep_tracking: after a review that plays a clean run to its end (no
    #: stop), tracking goes on with no 't' (with review_after_track only).
    keep_tracking: bool = True
    #: Press enter to release the grabbed point before 't' (the labeler releases it anyway
    #: when it moves to another frame).
    release_before_track: bool = False
    #: How late (seconds, the median) 'p' stops a review after the frame that needs
    #: mending: a simple reaction (:data:`~.timemodel.R_REACTION`, 0.24 s). It was 0.1 s
    #: (three frames), uncited; at 2x the cited one costs 0.029 s a frame more on the
    #: real walks (the steps back from where 'p' stops: 4.5 -> 14.2 per 100 frames).
    reaction_s: float = R_REACTION
    #: How much their reaction time varies from stop to stop: the sigma of its logarithm,
    #: around ``reaction_s`` (reaction times are skewed to the long side; 0.3, about a
    #: third, is an assumption; 0: the same every time).
    reaction_spread: float = 0.3
    #: The labeler's stop_rewind (seconds of playback 'p' goes back when it stops a
    #: review) as they set it: to their own reaction time (0: off; see the README's
    #: person's time section for what it saves).
    stop_rewind_s: float = R_REACTION
    #: How far (source px, per axis) the nearest whole-cell stop of the cursor may be from
    #: where they aim for them to put the point there rather than take the one-pixel steps
    #: (shift+arrows) the rest of the way. A cell is 10 px at 1280 wide (7 at 848): a point
    #: where a cell step lands is within half a cell of the aim. 0: every point to the pixel
    #: aimed at, placement noise and all (the annotator before: on the real walks, 19 of its
    #: 30 arrow keys per 100 frames were shift+arrows). At 3 px: 0.033 s a frame less on the
    #: real walks [-0.051, -0.014] at the same IoU (+0.003 [-0.000, +0.007]), paired over
    #: 24 runs; on the rendered walks keyframes and IoU within their seed-to-seed spread.
    fine_px: float = 3.0


@dataclass
class Effort:
    """What the annotator did."""

    frames: int = 0
    keyframes: int = 0
    points_moved: int = 0
    points_placed: int = 0
    keystrokes: int = 0
    keyframe_frames: list[int] = field(default_factory=list)
    #: Mental acts (KLM M) as issue 25 counts them: one per keyframe and one per point
    #: moved or line shifted (a point placed is counted apart, ``points_placed``; see
    #: :mod:`tuilabel.synth.timemodel`).
    decisions: int = 0
    lines_shifted: int = 0  # shift gestures ('{' '}' pressed once or more in a row)
    pointing: int = 0  # mouse pointing gestures (KLM P)
    watched_frames: int = 0  # frames played back while reviewing
    watched_s: float = 0.0  # ... in seconds, at the playback speed
    #: Keystrokes by what they did: "t", "review" ('r', 'p'), "step" (. , > <), "goto",
    #: "e", "m", "tab", "arrows", "enter", "c".
    by_kind: dict[str, int] = field(default_factory=dict)

    def press(self, kind: str, n: int = 1) -> None:
        self.keystrokes += n
        self.by_kind[kind] = self.by_kind.get(kind, 0) + n

    @property
    def track_presses(self) -> int:
        return self.by_kind.get("t", 0)

    @property
    def keystrokes_per_frame(self) -> float:
        return self.keystrokes / max(1, self.frames)

    def per_100(self, n: int) -> float:
        return 100.0 * n / max(1, self.frames)

    def watch(self, frames: int, fps: float, speed: float) -> None:
        """``frames`` frames played back at ``speed`` times the video's ``fps``."""
        self.watched_frames += frames
        self.watched_s += frames / (fps * speed)

    def time(self, ops: Operators = AVERAGE) -> TimeEstimate:
        """The person's time by the Keystroke-Level Model (:mod:`.timemodel`)."""
        return estimate(
            self.frames, self.keystrokes, self.decisions, self.pointing, self.watched_s, ops
        )


def _arc(line: np.ndarray) -> np.ndarray:
    """Arc length from the first point of ``line`` to each of its points."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])


def _point_at_arc(line: np.ndarray, at: float | np.ndarray) -> np.ndarray:
    """The point(s) of ``line`` at arc length(s) ``at`` from its start."""
    cum = _arc(line)
    return np.stack([np.interp(at, cum, line[:, 0]), np.interp(at, cum, line[:, 1])], axis=-1)


def resample(line: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced along the polyline ``line`` (by arc length)."""
    return _point_at_arc(line, np.linspace(0, _arc(line)[-1], n))


def distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 2) to the polyline ``line`` (M, 2)."""
    return project_to_polyline(points, line).distance


def cell_px(size_wh) -> int:
    """Source pixels per cursor step (one cell of the frame view, FRAME_COLUMNS wide),
    rounded as the labeler rounds it."""
    return max(1, round(size_wh[0] / FRAME_COLUMNS))


def _axis_plan(
    d: float, cell: int, at: float | None = None, size: float = math.inf
) -> tuple[int, int, int]:
    """Fewest presses of jump (5 cells), coarse (1 cell) and fine (1 px) steps, either way,
    that move the cursor from ``at`` by ``d`` source px (rounded to a pixel) along one axis,
    never leaving 0..size-1 on the way (the labeler clamps the cursor there): the signed
    counts (jumps, cells, pixels), pressed in that order."""
    target = int(round(d))
    jump = JUMP_CELLS * cell
    best: tuple[int, int, int] | None = None
    sign = 1 if target >= 0 else -1
    n = abs(target)
    for n_jump in (n // jump, n // jump + 1):
        rem = n - n_jump * jump
        for n_coarse in (rem // cell, rem // cell + 1):
            fine = rem - n_coarse * cell
            plan = (sign * n_jump, sign * n_coarse, sign * fine)
            if at is not None:
                mid = (at + plan[0] * jump, at + plan[0] * jump + plan[1] * cell)
                if any(not 0 <= m <= size - 1 for m in mid):
                    continue
            if best is None or sum(map(abs, plan)) < sum(map(abs, best)):
                best = plan
    return best if best is not None else (0, 0, target)


def _by_cells(d: float, cell: int, fine_px: float) -> float:
    """The move of ``d`` px a person makes along one axis: to the nearest whole-cell stop
    where that is within ``fine_px`` of it, else all of it."""
    stop = round(d / cell) * cell
    return stop if abs(d - stop) <= fine_px else d


def _cursor_keys(dx: float, dy: float, cell: int) -> int:
    """Keystrokes to move the cursor by (dx, dy) source px under the default keymap, to the
    pixel (the plans' estimate; see the module's docstring)."""
    return sum(abs(k) for k in (*_axis_plan(dx, cell), *_axis_plan(dy, cell)))


#: The keys of each axis step, by (axis, sign): jump, cell, pixel.
_STEP_KEYS = {
    (0, 1): ("ctrl+right", "right", "shift+right"),
    (0, -1): ("ctrl+left", "left", "shift+left"),
    (1, 1): ("ctrl+down", "down", "shift+down"),
    (1, -1): ("ctrl+up", "up", "shift+up"),
}


def _go(effort: Effort, at: int, to: int) -> None:
    """From frame ``at`` to ``to`` by the cheapest of '.'/',' steps with '>'/'<' skips
    (SKIP_FRAMES) and 'g', the frame number, enter."""
    k, r = divmod(abs(to - at), SKIP_FRAMES)
    steps = min(k + r, k + 1 + SKIP_FRAMES - r)  # short of it, or one skip past and back
    goto = 2 + len(str(to))
    if steps == 0:
        return
    if steps <= goto:
        effort.press("step", steps)
    else:
        effort.press("goto", goto)


@dataclass(frozen=True)
class KeyframeEdit:
    """One keyframe as the annotator made it: the path it started from (tracked, or copied
    from the frame before; None on an empty frame), the cursor, the keys, the points."""

    frame: int
    start: PathLabel | None
    cursor: np.ndarray
    keys: tuple[str, ...]
    points: np.ndarray


def _clip(p: np.ndarray, size_wh) -> np.ndarray:
    return np.array([np.clip(p[0], 0, size_wh[0] - 1), np.clip(p[1], 0, size_wh[1] - 1)])


class SimulatedAnnotator:
    """Labels ``source`` given the truth ``truth`` (frame -> FrameLabel of the true line)."""

    def __init__(
        self,
        habits: Habits,
        config: TrackConfig | None = None,
        dense_truth: dict[int, np.ndarray] | None = None,
    ) -> None:
        self.habits = habits
        self.config = config or TrackConfig()
        self.rng = np.random.default_rng(habits.seed)
        #: Their reaction times (a stream of its own: the placement noise stays the same).
        self.reaction_rng = np.random.default_rng([habits.seed, 1])
        #: The true centre line densely sampled (a label file holds at most 10 points, whose
        #: chords cut the corners of a winding trail): used to judge drift when given.
        self.dense = dense_truth or {}
        self.cursor: np.ndarray | None = None  # the labeler's cursor, kept across frames
        self.cap = min(MAX_POINTS, habits.points)
        #: Every keyframe edit with the keys it took (a test replays them in the labeler).
        self.edits: list[KeyframeEdit] = []

    def label(self, source: FrameSource, truth: Labels) -> tuple[Labels, Effort]:
        size = source.info.size_wh
        n = source.info.frame_count
        labels = Labels()
        effort = Effort(frames=n)
        frames_with_truth = sorted(f for f in truth.frames if f < n)
        if not frames_with_truth:
            return labels, effort
        f = frames_with_truth[0]
        w, h = size
        self.cursor = np.array([w / 2.0, h * START_ROW])
        self._new_keyframe(labels, f, truth, size, effort, previous=None)
        fps, speed = source.info.fps, self.habits.review_speed
        goes_on = False  # tracking goes on by itself (the labeler's keep_tracking)
        while f < n - 1:
            later = [k for k in labels.keyframes() if k > f]
            run = propagate(
                source, f, labels[f], self.habits.track_frames, self.config, stop_at=later
            )
            if not goes_on:
                effort.press("t")
            goes_on = False
            labels.update(run.frames)
            tracked = sorted(run.frames)
            at = tracked[-1] if tracked else f  # where the view is after 't'
            bad = next((g for g in tracked if self._needs_fix(labels[g], truth.get(g), g)), None)
            if tracked and not self.habits.review_after_track:
                effort.press("review")  # 'r': play the tracked frames back
            if bad is not None:
                # 'p' stops the review a reaction time late (later in frames when it plays
                # faster), and the labeler goes back by its stop_rewind; there they mend
                # that frame, or step (',' or '.') to the bad one.
                reaction = self.habits.reaction_s
                if self.habits.reaction_spread:
                    reaction *= math.exp(self.reaction_rng.normal(0, self.habits.reaction_spread))
                stopped, at = self._stop(bad, f, tracked[-1], reaction, fps, speed)
                effort.press("review")
                effort.watch(stopped - f, fps, speed)
                if (
                    self.habits.correct_where_stopped
                    and truth.get(at) is not None
                    and self._needs_fix(labels[at], truth[at], at)
                ):
                    bad = at
                else:
                    effort.press("step", abs(at - bad))
                    at = bad
            elif tracked:
                effort.watch(tracked[-1] - f, fps, speed)
            respace = False
            if bad is None and run.stop is not None and run.stop.frame < n:
                bad = run.stop.frame  # tracking stopped: the person labels that frame
                respace = run.stop.reason == "same_height"  # "readjust the points"
            if bad is None:
                if not tracked:
                    break
                f = tracked[-1]  # the view already lands on the last tracked frame
                goes_on = self._goes_on(run)
                continue
            if truth.get(bad) is None:
                # No truth here (a frame the truth leaves out): the person labels the next
                # frame that shows the path.
                later_truth = [g for g in frames_with_truth if g > bad]
                if not later_truth:
                    break
                bad = later_truth[0]
            _go(effort, at, bad)
            previous = labels.get(bad)
            copied = previous is None
            if copied:
                previous = labels.get(bad - 1)
            self._new_keyframe(labels, bad, truth, size, effort, previous, respace, copied)
            if self.habits.blend:
                res = backward_blend(source, labels, bad, self.config)
                labels.update(res.edits)
            f = bad
        return labels, effort

    def _goes_on(self, run) -> bool:
        """Whether the labeler tracks on by itself after this run's review played to its
        end (as ``Session.tracking_goes_on``: :meth:`TrackRun.ran_through` its N frames)."""
        h = self.habits
        return h.keep_tracking and h.review_after_track and run.ran_through(h.track_frames)

    def _stop(
        self, bad: int, start: int, last: int, reaction_s: float, fps: float, speed: float
    ) -> tuple[int, int]:
        """Where 'p' stops a review that started at ``start`` and shows frame ``bad`` drifted
        (a reaction later, in frames of playback at ``speed``; no later than the ``last``
        frame tracked), and where the view lands after the labeler's stop_rewind (no
        earlier than ``start``)."""
        stopped = min(bad + round(reaction_s * fps * speed), last)
        return stopped, max(start, stopped - round(self.habits.stop_rewind_s * fps * speed))

    def _needs_fix(self, label: FrameLabel | None, truth: FrameLabel | None, f: int) -> bool:
        """Any path drifted past the tolerance, with too few points, or stopping well short
        of either end of its trail (its far end, or where it enters the view: the polygon,
        widest at the bottom, would miss it); a trail in view with no path on it, or a path
        on none: what makes a person correct a frame."""
        if truth is None:
            return False
        drawn = label.drawn if label is not None else {}
        for p, t in enumerate(truth.paths):
            if len(t) == 0:
                continue
            path = drawn.get(p)
            if path is None or len(path) < self.habits.min_points:
                return True
            line = self._line(f, truth, p)
            if self._drift_path(path.xy, line) > self.habits.tolerance_px:
                return True
            if _short_of_end(path.xy, line) > self.habits.coverage_px:
                return True
            if _short_of_start(path.xy, line) > self.habits.coverage_px:
                return True
        return any(p >= len(truth.paths) or len(truth.paths[p]) == 0 for p in drawn)

    def _line(self, f: int, truth: FrameLabel, p: int = 0) -> np.ndarray:
        return _true_line(self.dense.get(f), truth, p)

    def _drift(self, label: FrameLabel | None, truth: FrameLabel | None, f: int = -1) -> float:
        """How far the drawn line (path 0) is off the trail; see :meth:`_drift_path`."""
        if label is None or truth is None:
            return math.inf if truth is not None else 0.0
        return self._drift_path(label.paths[0].xy, self._line(f, truth))

    def _drift_path(self, xy: np.ndarray, line: np.ndarray) -> float:
        """How far a drawn line is off the trail: its points from the trail, and the trail
        (over the stretch the line spans) from the line, so a chord cutting a bend counts
        (while they would still insert a point)."""
        off = float(distance_to_polyline(xy, line).max())
        if 2 <= len(xy) < self.cap:  # a chord they could mend by inserting a point
            off = max(off, float(_chord_errors(xy, line).max()))
        return off

    def _new_keyframe(
        self,
        labels: Labels,
        f: int,
        truth: Labels,
        size,
        effort: Effort,
        previous: FrameLabel | None,
        respace: bool = False,
        copied: bool = False,
    ) -> None:
        """Label frame ``f``: every trail in view (path p on truth path p). Path 0 as ever;
        another path, tracked here already, is switched to ('s') and mended; one not yet
        drawn is started ('+') with the cursor where its trail starts (its fork, or the
        bottom row); a path on no trail any more is deleted ('s', 'D')."""
        t = truth[f]
        effort.keyframes += 1
        effort.decisions += 1
        effort.keyframe_frames.append(f)
        keys = _Keys(self.cursor, effort, size, self.habits.fine_px)
        start_cursor = keys.cursor.copy()
        before = previous.drawn if previous is not None else {}
        if before and copied:
            keys.press("c")  # the tracked frame before, copied onto this one
        out: list[PathLabel] = []
        first: tuple[PathLabel | None, np.ndarray] | None = None
        for p, tp in enumerate(t.paths):
            if len(tp) == 0:
                out.append(EMPTY_PATH)
                continue
            line = self._line(f, t, p)
            old = before.get(p)
            keys.grabbed = None
            if old is not None:
                if p > 0:
                    keys.press("s")  # the next path becomes the active one
                # A full path that stops short of the trail's end is spread out along it.
                full = (
                    len(old) >= self.cap and _short_of_end(old.xy, line) > self.habits.coverage_px
                )
                pts, ids = self._mend(old, line, keys, effort, respace or full)
            elif p == 0:
                pts, ids = np.zeros((0, 2)), []
            else:
                # '+': a new path, its first point at the cursor, moved to where it starts.
                start = line[0] + (self.rng.normal(0, self.habits.noise_px), 0.0)
                keys.move(_clip(start, size))
                keys.press("plus")
                pts, ids = keys.cursor[None].copy(), [labels.next_point_id(p)]
                keys.grabbed = None
                effort.points_placed += 1
            pts, ids = self._extend(pts, ids, line, labels, keys, effort, size, p)
            pts, ids = self._insert(pts, ids, line, labels, keys, effort, p)
            if keys.grabbed is not None and self.habits.release_before_track:
                keys.press("enter")  # release the point
            out.append(PathLabel.from_xy(pts, ids, "manual"))
            if p == 0:
                first = (old, pts)
        for p in before:
            if p >= len(t.paths) or len(t.paths[p]) == 0:
                keys.press("s")  # to the path that is on no trail now, and delete it
                keys.press("D")
        self.cursor = keys.cursor
        labels.set(f, FrameLabel.placed(out))
        if len(t.paths) == 1 and first is not None:  # the labeler replays these (one path)
            self.edits.append(
                KeyframeEdit(f, first[0], start_cursor, tuple(keys.log), first[1].copy())
            )

    def _target(self, at: np.ndarray, line: np.ndarray, cell: int) -> np.ndarray:
        """Where a person puts a point that is at ``at``: on the trail, by the cheaper of a
        move across (same row) or to the nearest spot on it (cursor steps of ``cell`` px),
        with placement noise."""
        return _aim(at, line, cell) + self.rng.normal(0, self.habits.noise_px, 2)

    def _mend(self, old: PathLabel, line: np.ndarray, keys: _Keys, effort: Effort, respace: bool):
        """Keep the points that are on the trail and move the ones that drifted onto it (tab
        to each, arrows, so each keeps its identity: its ground spot, as a person's would);
        the first one is brought down to the bottom row. ``respace`` ("readjust the
        points") moves every point."""
        tol = self.habits.tolerance_px / 2
        pts = old.xy.copy()
        ids = list(old.ids)
        if self.habits.shift_lines and not respace:
            pts = self._shift(pts, line, keys, effort)
        spread = resample(line, len(pts)) if respace else None
        need = range(len(pts)) if respace else _off_trail(pts, line, tol)
        for i in need:
            if i == 0:  # the line's end: on the bottom row, where the trail leaves the image
                dest = line[0] + (self.rng.normal(0, self.habits.noise_px), 0.0)
            elif spread is not None:  # spread out evenly along the trail again
                dest = spread[i] + self.rng.normal(0, self.habits.noise_px, 2)
            else:
                dest = self._target(pts[i], line, keys.cell)
            keys.grab(i, pts)
            pts[i] = keys.move(_clip(dest, keys.size_wh))
            effort.points_moved += 1
            effort.decisions += 1
        return pts, ids

    def _shift(self, pts: np.ndarray, line: np.ndarray, keys: _Keys, effort: Effort) -> np.ndarray:
        """Shift the line across by whole cells ('{' '}': nothing grabbed, the whole line;
        a point grabbed, it and every point after it) where that, and then moving one by
        one the points still off the trail, takes less time than moving the drifted points
        one by one (the plan is timed with the Keystroke-Level Model's operators)."""
        tol = self.habits.tolerance_px / 2
        n, cell = len(pts), keys.cell
        ops = AVERAGE

        def one_by_one(p: np.ndarray, grabbed: int | None) -> float:
            t = 0.0
            for i in _off_trail(p, line, tol):
                dest = line[0] if i == 0 else _aim(p[i], line, cell)
                presses = _tab_presses(grabbed, i, n) + _cursor_keys(*(dest - p[i]), cell)
                t += ops.mental + ops.keystroke * presses
                grabbed = i
            return t

        best_t, best = one_by_one(pts, None), None
        across = _across(pts, line)
        for start in range(n):
            # As far as lays the part on the trail best (not a cell short to save a key).
            c = int(round(float(np.median(across[start:])) / cell))
            if c == 0:
                continue
            moved = _shifted(pts, start, c * cell, keys.size_wh)
            grab = _tab_presses(None, start, n) if start else 0
            t = ops.mental + ops.keystroke * (grab + abs(c))
            t += one_by_one(moved, start if start else None)
            if t < best_t - 1e-9:
                best_t, best = t, (start, c)
        if best is None:
            return pts
        start, c = best
        if start:
            keys.grab(start, pts)
        pts = keys.shift(c, pts, start)
        effort.lines_shifted += 1
        effort.decisions += 1
        return pts

    def _insert(self, pts, ids, line, labels: Labels, keys: _Keys, effort: Effort, path: int = 0):
        """Where a segment cuts a bend, tab to its first point, insert one midway ('m') and
        nudge it onto the trail, worst segment first; then, while the line has fewer points
        than the habits' ``min_points`` and ``lay_points``, the same in its longest segment."""
        ids = list(ids)
        nxt = max(labels.next_point_id(path), max(ids, default=-1) + 1)
        fewest = max(self.habits.min_points, min(self.habits.lay_points, self.cap))
        while 2 <= len(pts) < self.cap:
            err = _chord_errors(pts, line, per_segment=True)
            i = int(np.argmax(err))
            if err[i] <= self.habits.tolerance_px / 2:
                if len(pts) >= fewest:
                    break
                i = int(np.argmax(np.linalg.norm(np.diff(pts, axis=0), axis=1)))  # sparse
            keys.grab(i, pts)
            mid = keys.insert(i, pts)
            dest = keys.move(_clip(self._target(mid, line, keys.cell), keys.size_wh))
            pts = np.concatenate([pts[: i + 1], dest[None], pts[i + 1 :]])
            ids.insert(i + 1, nxt)
            nxt += 1
            effort.points_placed += 1
        return pts, ids

    def _extend(
        self, pts, ids, line, labels: Labels, keys: _Keys, effort: Effort, size, path: int = 0
    ):
        """Add points at the far end with the extend key until the path reaches the trail's
        end: each lands where the line probably goes on and is nudged onto the trail; the
        first point of an empty frame starts on the bottom row below the cursor."""
        h = size[1]
        shape = PathShape.for_size(size)
        reach = self.habits.coverage_px / 2
        total = float(_arc(line)[-1])
        pts = np.asarray(pts, float).reshape(-1, 2)
        ids = list(ids)
        nxt = max(labels.next_point_id(path), max(ids, default=-1) + 1)
        while len(pts) < self.cap:
            if len(pts):
                if _short_of_end(pts, line) <= reach:
                    break  # the path reaches the trail's end
                guess = extend_line(pts, shape)
                if guess is None:
                    break
            else:
                guess = np.array([keys.cursor[0], h - 1.0])
            keys.extend(guess, len(pts))
            beyond = False
            if not len(pts):  # 'e' started it on the bottom row: nudged across only
                dest = line[0] + (self.rng.normal(0, self.habits.noise_px), 0.0)
            else:
                # On along the trail by the step 'e' took: the person's idea of the next
                # point, which the guess only approximates on a bend.
                # Stretched where ten points would not reach the trail's end at this pace.
                at = float(project_to_polyline(pts[-1:], line).arc[0])
                left = self.cap - len(pts)
                at += max(MIN_STEP_PX, float(np.linalg.norm(guess - pts[-1])), (total - at) / left)
                beyond = total - at <= reach
                dest = _point_at_arc(line, min(at, total))
                dest = dest + self.rng.normal(0, self.habits.noise_px, 2)
            dest = keys.move(_clip(dest, size))
            pts = np.concatenate([pts, dest[None]])
            ids.append(nxt)
            nxt += 1
            effort.points_placed += 1
            if beyond:
                break
        return pts, ids


class _Keys:
    """The labeler's cursor and grab state, counting (and logging) every key pressed."""

    def __init__(self, cursor: np.ndarray, effort: Effort, size_wh, fine_px: float = 0.0) -> None:
        self.cursor = np.array(cursor, float)
        self.effort = effort
        self.size_wh = size_wh
        self.cell = cell_px(size_wh)
        self.fine_px = fine_px
        self.grabbed: int | None = None
        self.log: list[str] = []

    def press(self, key: str, n: int = 1) -> None:
        kind = "arrows" if key.rpartition("+")[2] in ("left", "right", "up", "down") else key
        kind = "shift" if kind.endswith("_curly_bracket") else kind
        self.effort.press("tab" if kind == "shift+tab" else kind, n)
        self.log += [key] * n

    def move(self, dest: np.ndarray) -> np.ndarray:
        """Arrows (jump, cell, pixel) from the cursor to ``dest`` (to the nearest pixel,
        or to the nearest whole-cell stop where that is within ``fine_px``); a grabbed point
        follows. Returns where the cursor landed."""
        for axis in (0, 1):
            d = dest[axis] - self.cursor[axis]
            by_cells = _by_cells(d, self.cell, self.fine_px)
            if 0 <= self.cursor[axis] + by_cells <= self.size_wh[axis] - 1:
                d = by_cells
            plan = _axis_plan(d, self.cell, self.cursor[axis], self.size_wh[axis])
            steps = (JUMP_CELLS * self.cell, self.cell, 1)
            for count, key_of, step in zip(plan, range(3), steps, strict=True):
                if count:
                    sign = 1 if count > 0 else -1
                    self.press(_STEP_KEYS[axis, sign][key_of], abs(count))
                    self.cursor[axis] += count * step
        return self.cursor.copy()

    def grab(self, i: int, pts: np.ndarray) -> None:
        """tab (forward) or shift+tab (backward) until point ``i`` is grabbed."""
        forward, backward = _tab_steps(self.grabbed, i, len(pts))
        if forward <= backward:
            self.press("tab", forward)
        else:
            self.press("shift+tab", backward)
        self.grabbed = i
        self.cursor = np.array(pts[i], float)

    def shift(self, cells: int, pts: np.ndarray, start: int) -> np.ndarray:
        """'}' (right) or '{' (left) ``|cells|`` times: the points from ``start`` on move
        across by a cell each press (kept inside the frame); a grabbed point keeps the
        cursor on it. Returns the points."""
        key = "right_curly_bracket" if cells > 0 else "left_curly_bracket"
        self.press(key, abs(cells))
        out = _shifted(pts, start, cells * self.cell, self.size_wh)
        if self.grabbed is not None:
            self.cursor = np.array(out[self.grabbed], float)
        return out

    def extend(self, at: np.ndarray, index: int) -> None:
        """'e': a new point at ``at``, grabbed, the cursor on it."""
        self.press("e")
        self.grabbed = index
        self.cursor = np.array(at, float)

    def insert(self, i: int, pts: np.ndarray) -> np.ndarray:
        """'m' with point ``i`` grabbed: a new point midway to the next, grabbed."""
        self.press("m")
        self.grabbed = i + 1
        self.cursor = (np.asarray(pts[i], float) + pts[i + 1]) / 2
        return self.cursor.copy()


def _tab_steps(grabbed: int | None, i: int, n: int) -> tuple[int, int]:
    """tab presses forward, and shift+tab presses backward, from ``grabbed`` (None:
    nothing grabbed) to point ``i`` of ``n``."""
    if grabbed is None:
        return i + 1, n - i
    return (i - grabbed) % n, (grabbed - i) % n


def _tab_presses(grabbed: int | None, i: int, n: int) -> int:
    return min(_tab_steps(grabbed, i, n))


def _shifted(pts: np.ndarray, start: int, dx: float, size_wh) -> np.ndarray:
    """``pts`` with the points from ``start`` on moved across by ``dx``, inside the frame
    (as the labeler's line shift keeps them)."""
    out = np.array(pts, float)
    out[start:, 0] = np.clip(out[start:, 0] + dx, 0, size_wh[0] - 1)
    return out


def _off_trail(pts: np.ndarray, line: np.ndarray, tol: float) -> list[int]:
    """The points a person moves: off the trail by more than ``tol``, and the first one
    when it is above the trail's bottom end by more than ``tol``."""
    off = project_to_polyline(pts, line).distance
    return [i for i in range(len(pts)) if off[i] > tol or (i == 0 and pts[0, 1] < line[0, 1] - tol)]


def _aim(at: np.ndarray, line: np.ndarray, cell: int) -> np.ndarray:
    """Where a point at ``at`` goes on the trail: the cheaper (in cursor keys) of the spot
    across on its row and the nearest spot on the trail."""
    options = [project_to_polyline(at[None], line).closest[0]]
    row = _point_at_row(line, at[1])
    if row is not None:
        options.append(row)
    return min(options, key=lambda q: _cursor_keys(*(q - at), cell))


def _across(pts: np.ndarray, line: np.ndarray) -> np.ndarray:
    """How far across (x) the trail lies from each point, on the point's row (or, where
    the trail does not cross that row, at its nearest spot)."""
    out = np.empty(len(pts))
    near = project_to_polyline(pts, line).closest
    for i, p in enumerate(pts):
        row = _point_at_row(line, p[1])
        out[i] = (row[0] if row is not None else near[i][0]) - p[0]
    return out


def _chord_errors(pts: np.ndarray, line: np.ndarray, per_segment: bool = False) -> np.ndarray:
    """How far the trail ``line`` strays from each segment of the polyline ``pts`` over the
    stretch between the segment's ends (their nearest spots on the trail)."""
    arc = project_to_polyline(pts, line).arc
    cum = _arc(line)
    out = np.zeros(len(pts) - 1)
    for i in range(len(pts) - 1):
        lo, hi = sorted((arc[i], arc[i + 1]))
        inside = line[(cum > lo) & (cum < hi)]
        if len(inside):
            out[i] = distance_to_polyline(inside, pts[i : i + 2]).max()
    return out if per_segment else np.array([out.max(initial=0.0)])


def _short_of_end(pts: np.ndarray, line: np.ndarray) -> float:
    """How far along the trail ``line`` its far end lies beyond the last point of ``pts``."""
    return float(_arc(line)[-1] - project_to_polyline(np.asarray(pts)[-1:], line).arc[0])


def _short_of_start(pts: np.ndarray, line: np.ndarray) -> float:
    """How far along the trail ``line`` the first point of ``pts`` lies from its start."""
    return float(project_to_polyline(np.asarray(pts)[:1], line).arc[0])


def _point_at_row(line: np.ndarray, y: float) -> np.ndarray | None:
    """The first point of ``line`` (from its bottom) on row ``y``, if it crosses it."""
    ys = line[:, 1]
    for j in range(len(line) - 1):
        y0, y1 = ys[j], ys[j + 1]
        if min(y0, y1) <= y <= max(y0, y1) and y0 != y1:
            t = (y - y0) / (y1 - y0)
            return line[j] + t * (line[j + 1] - line[j])
    return None


def _true_line(dense, truth: FrameLabel, p: int) -> np.ndarray:
    """Path ``p``'s true line in a frame: its dense line where given (``dense``: one line,
    path 0's, or a list with one per path), else the truth file's points."""
    if isinstance(dense, list | tuple):
        dense = dense[p] if p < len(dense) else None
    elif p > 0:
        dense = None
    return dense if dense is not None else truth.paths[p].xy


def compare_with_truth(
    labels: Labels, truth: Labels, size_wh, dense: dict[int, object] | None = None
) -> dict[str, float]:
    """Point error (distance of each path's labeled points to its true line) and mean IoU of
    the frames' polygons (the union of their paths, as ``tuilabel agree`` scores them).
    ``dense``: frame -> the true line, or a list of them (one per path)."""
    shape = PathShape.for_size(size_wh)
    errs, ious = [], []
    dense = dense or {}
    for f, t in truth.frames.items():
        lab = labels.get(f)
        d = dense.get(f)
        lines = [_true_line(d, t, p) for p in range(len(t.paths))]
        tpoly = frame_polygon([ln for ln, tp in zip(lines, t.paths, strict=True) if len(tp)], shape)
        if lab is None:
            ious.append(0.0)
            continue
        drawn = lab.drawn
        for p, line in enumerate(lines):
            if p in drawn:
                errs.append(distance_to_polyline(drawn[p].xy, line))
        lpoly = frame_polygon([q.xy for q in drawn.values()], shape)
        union = tpoly.union(lpoly).area
        ious.append(tpoly.intersection(lpoly).area / union if union > 0 else 0.0)
    e = np.concatenate(errs) if errs else np.array([np.nan])
    return {
        "mean_error_px": float(np.mean(e)),
        "p95_error_px": float(np.percentile(e, 95)),
        "mean_iou": float(np.mean(ious)) if ious else float("nan"),
        # the worst frames: a mean hides a stretch of labels well off the path
        "p5_iou": float(np.percentile(ious, 5)) if ious else float("nan"),
        "labeled_frames": float(sum(1 for f in truth.frames if f in labels)),
    }
