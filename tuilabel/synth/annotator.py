"""A simulated annotator: labels a walk through the same core calls the labeler's keys make.

It places points on the truth (with a person's placement noise), tracks forward N frames
(``t``), reviews the tracked frames, and where the tracked line drifts from the truth by more
than its tolerance, or tracking stopped, it corrects that frame as a new keyframe (grabbing and
moving the points, so their identities are kept) and the backward blend runs. It counts what a
person would have had to do: keyframes, points moved, and keystrokes under the default keymap
(cursor steps counted one by one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.frames import FrameSource
from ..core.geometry import PathShape, path_polygon
from ..core.labels import FrameLabel, Labels, PathLabel
from ..core.lk import TrackConfig
from ..core.track import backward_blend, propagate

#: Default keymap costs (see the labeler's bindings): a cursor step (one cell, ~8 source px at
#: 160 columns), and ctrl+arrows jumping five cells.
COARSE_STEP_PX = 8
JUMP_CELLS = 5


@dataclass(frozen=True)
class Habits:
    """How one simulated person works."""

    seed: int = 0
    points: int = 8  # points placed on a fresh keyframe
    noise_px: float = 2.0  # placement noise (standard deviation, source px)
    tolerance_px: float = 10.0  # drift that makes them correct a frame
    track_frames: int = 30  # N of the 't' key
    blend: bool = True  # backward blend on commit ('b')
    coverage_px: float = 60.0  # re-label when the path ends this far short of the trail's end
    min_points: int = 4  # re-label when fewer points are left


@dataclass
class Effort:
    """What the annotator did."""

    frames: int = 0
    keyframes: int = 0
    points_moved: int = 0
    points_placed: int = 0
    keystrokes: int = 0
    track_presses: int = 0
    keyframe_frames: list[int] = field(default_factory=list)

    @property
    def keystrokes_per_frame(self) -> float:
        return self.keystrokes / max(1, self.frames)

    def per_100(self, n: int) -> float:
        return 100.0 * n / max(1, self.frames)


def resample(line: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced along the polyline ``line`` (by arc length)."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.linspace(0, arc[-1], n)
    return np.column_stack([np.interp(at, arc, line[:, 0]), np.interp(at, arc, line[:, 1])])


def distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 2) to the polyline ``line`` (M, 2)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    denom = np.maximum((ab**2).sum(1), 1e-12)
    ap = points[:, None, :] - a[None]
    t = np.clip((ap * ab[None]).sum(-1) / denom[None], 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1).min(axis=1)


def _axis_keys(d: float) -> int:
    """Fewest presses of jump (5 cells), coarse (1 cell) and fine (1 px) steps, either way,
    that move the cursor ``d`` source px along one axis."""
    d = abs(d)
    jump = JUMP_CELLS * COARSE_STEP_PX
    best = None
    for n_jump in (int(d // jump), int(d // jump) + 1):
        rem = abs(d - n_jump * jump)
        for n_coarse in (int(rem // COARSE_STEP_PX), int(rem // COARSE_STEP_PX) + 1):
            fine = int(round(abs(rem - n_coarse * COARSE_STEP_PX)))
            keys = n_jump + n_coarse + fine
            best = keys if best is None else min(best, keys)
    return int(best)


def _cursor_keys(dx: float, dy: float) -> int:
    """Keystrokes to move the cursor by (dx, dy) source px under the default keymap."""
    return _axis_keys(dx) + _axis_keys(dy)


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
        #: The true centre line densely sampled (a label file holds at most 10 points, whose
        #: chords cut the corners of a winding trail): used to judge drift when given.
        self.dense = dense_truth or {}

    def _place(self, truth_xy: np.ndarray, size_wh) -> np.ndarray:
        pts = resample(truth_xy, min(self.habits.points, 10))
        pts = pts + self.rng.normal(0, self.habits.noise_px, pts.shape)
        w, h = size_wh
        return np.column_stack([np.clip(pts[:, 0], 0, w - 1), np.clip(pts[:, 1], 0, h - 1)])

    def label(self, source: FrameSource, truth: Labels) -> tuple[Labels, Effort]:
        size = source.info.size_wh
        n = source.info.frame_count
        labels = Labels()
        effort = Effort(frames=n)
        frames_with_truth = sorted(f for f in truth.frames if f < n)
        if not frames_with_truth:
            return labels, effort
        f = frames_with_truth[0]
        self._new_keyframe(labels, f, truth, size, effort, previous=None)
        while f < n - 1:
            later = [k for k in labels.keyframes() if k > f]
            run = propagate(
                source, f, labels[f], self.habits.track_frames, self.config, stop_at=later
            )
            effort.track_presses += 1
            effort.keystrokes += 1  # 't'
            labels.update(run.frames)
            tracked = sorted(run.frames)
            bad = next((g for g in tracked if self._needs_fix(labels[g], truth.get(g), g)), None)
            respace = False
            if bad is None and run.stop is not None and run.stop.frame < n:
                bad = run.stop.frame  # tracking stopped: the person labels that frame
                respace = run.stop.reason == "same_height"  # "readjust the points"
            if bad is None:
                if not tracked:
                    break
                f = tracked[-1]
                effort.keystrokes += 0  # the view already lands on the last tracked frame
                continue
            if truth.get(bad) is None:
                f = bad
                continue
            effort.keystrokes += 2 + len(str(bad))  # g, the frame number, enter
            previous = labels.get(bad) or labels.get(bad - 1)
            self._new_keyframe(labels, bad, truth, size, effort, previous, respace)
            if self.habits.blend:
                res = backward_blend(source, labels, bad, self.config)
                labels.update(res.edits)
            f = bad
        return labels, effort

    def _needs_fix(self, label: FrameLabel | None, truth: FrameLabel | None, f: int) -> bool:
        """Drifted past the tolerance, too few points, or stopping well short of the trail's
        far end: what makes a person correct a frame."""
        if truth is None:
            return False
        if label is None or len(label.paths[0]) < self.habits.min_points:
            return True
        if self._drift(label, truth, f) > self.habits.tolerance_px:
            return True
        top_label = label.paths[0].xy[:, 1].min()
        top_truth = self._line(f, truth)[:, 1].min()
        return bool(top_label - top_truth > self.habits.coverage_px)

    def _line(self, f: int, truth: FrameLabel) -> np.ndarray:
        dense = self.dense.get(f)
        return dense if dense is not None else truth.paths[0].xy

    def _drift(self, label: FrameLabel | None, truth: FrameLabel | None, f: int = -1) -> float:
        if label is None or truth is None:
            return math.inf if truth is not None else 0.0
        return float(distance_to_polyline(label.paths[0].xy, self._line(f, truth)).max())

    def _new_keyframe(
        self,
        labels: Labels,
        f: int,
        truth: Labels,
        size,
        effort: Effort,
        previous: FrameLabel | None,
        respace: bool = False,
    ) -> None:
        target = self._place(self._line(f, truth[f]), size)
        effort.keyframes += 1
        effort.keyframe_frames.append(f)
        if previous is None or not previous.paths:
            # Place fresh points: cursor from the frame centre to each point, then space.
            cursor = np.array(size, float) / 2
            ids = list(range(labels.next_point_id(0), labels.next_point_id(0) + len(target)))
            for p in target:
                effort.keystrokes += _cursor_keys(*(p - cursor)) + 1
                cursor = p
            effort.points_placed += len(target)
        elif respace or len(previous.paths[0]) < self.habits.min_points:
            target, ids = self._respace(previous.paths[0], target, labels, effort)
        else:
            target, ids = self._mend(
                previous.paths[0], self._line(f, truth[f]), labels, effort, size
            )
        labels.set(f, FrameLabel((PathLabel.from_xy(target, ids, "manual"),)))

    def _respace(self, old: PathLabel, target: np.ndarray, labels: Labels, effort: Effort):
        """Move every existing point to its new place (tab, cursor steps, enter), add or
        delete the difference: what "readjust the points" takes."""
        keep = min(len(old), len(target))
        ids = list(old.ids[:keep])
        for i in range(keep):
            effort.points_moved += 1
            effort.keystrokes += 2 + _cursor_keys(*(target[i] - old.xy[i]))
        cursor = old.xy[keep - 1] if keep else target[0]
        nxt = labels.next_point_id(0)
        for p in target[keep:]:
            effort.keystrokes += _cursor_keys(*(p - cursor)) + 1
            effort.points_placed += 1
            ids.append(nxt)
            nxt += 1
            cursor = p
        effort.keystrokes += len(old) - keep  # x deletes the extra points
        return target, ids

    def _mend(self, old: PathLabel, line: np.ndarray, labels: Labels, effort: Effort, size):
        """Keep the points that are on the trail, move the ones that drifted onto it, bring
        the first one down to the bottom row, and add points at the far end where the path
        stops short: each point keeps its identity (its ground spot), as a person's would."""
        tol = self.habits.tolerance_px / 2
        pts = old.xy.copy()
        ids = list(old.ids)
        near, arc = _project(pts, line)
        off = np.linalg.norm(pts - near, axis=1)
        for i in range(len(pts)):
            bottom = i == 0 and pts[0, 1] < line[0, 1] - tol
            if off[i] > tol or bottom:
                dest = line[0] if bottom else near[i]
                dest = dest + self.rng.normal(0, self.habits.noise_px, 2)
                effort.points_moved += 1
                effort.keystrokes += 2 + _cursor_keys(*(dest - pts[i]))
                pts[i] = dest
        # Extend to the trail's far end: new points appended (space) beyond the last one.
        seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
        total = float(seg.sum())
        last_arc = float(arc[-1]) if len(arc) else 0.0
        room = min(10 - len(pts), max(0, self.habits.points - len(pts) + 2))
        gap = total - last_arc
        spacing = total / max(1, self.habits.points - 1)
        n_new = min(room, int(gap // spacing)) if gap > self.habits.coverage_px / 2 else 0
        if n_new > 0:
            at = np.linspace(last_arc, total, n_new + 1)[1:]
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            new = np.column_stack([np.interp(at, cum, line[:, 0]), np.interp(at, cum, line[:, 1])])
            new = new + self.rng.normal(0, self.habits.noise_px, new.shape)
            cursor = pts[-1]
            nxt = labels.next_point_id(0)
            for p in new:
                effort.keystrokes += _cursor_keys(*(p - cursor)) + 1
                effort.points_placed += 1
                cursor = p
            pts = np.concatenate([pts, new])
            ids += list(range(nxt, nxt + len(new)))
        w, h = size
        pts[:, 0] = np.clip(pts[:, 0], 0, w - 1)
        pts[:, 1] = np.clip(pts[:, 1], 0, h - 1)
        return pts, ids


def _project(points: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each point's nearest point on ``line`` and its arc-length position there."""
    a, b = line[:-1], line[1:]
    ab = b - a
    seg_len = np.linalg.norm(ab, axis=1)
    arc0 = np.concatenate([[0.0], np.cumsum(seg_len)])[:-1]
    ap = points[:, None, :] - a[None]
    t = np.clip((ap * ab[None]).sum(-1) / np.maximum((ab**2).sum(1), 1e-12)[None], 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(points[:, None, :] - closest, axis=-1)
    j = d.argmin(axis=1)
    idx = np.arange(len(points))
    return closest[idx, j], arc0[j] + t[idx, j] * seg_len[j]


def compare_with_truth(
    labels: Labels, truth: Labels, size_wh, dense: dict[int, np.ndarray] | None = None
) -> dict[str, float]:
    """Point error (distance of labeled points to the true line) and mean IoU of polygons."""
    shape = PathShape.for_size(size_wh)
    errs, ious = [], []
    dense = dense or {}
    for f, t in truth.frames.items():
        lab = labels.get(f)
        line = dense.get(f, t.paths[0].xy)
        tp = path_polygon(line, shape)
        if lab is None:
            ious.append(0.0)
            continue
        errs.append(distance_to_polyline(lab.paths[0].xy, line))
        lp = path_polygon(lab.paths[0].xy, shape)
        union = tp.union(lp).area
        ious.append(tp.intersection(lp).area / union if union > 0 else 0.0)
    e = np.concatenate(errs) if errs else np.array([np.nan])
    return {
        "mean_error_px": float(np.mean(e)),
        "p95_error_px": float(np.percentile(e, 95)),
        "mean_iou": float(np.mean(ious)) if ious else float("nan"),
        "labeled_frames": float(sum(1 for f in truth.frames if f in labels)),
    }
