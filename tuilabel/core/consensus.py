"""Two annotators' labels of one video made into one: the mean line, and frames worst first.

A frame's disagreement is the IoU of A's and B's path polygons (as ``tuilabel agree``
scores it: the union of a frame's paths, 0 where only one annotator labeled it). The mean of
two lines pairs the frame's paths by the overlap of their polygons (as ``agree --per-path``
does) and, for each pair, matches points by arc length as the backward blend does: the
points of both lines at the same fraction of their lengths, halfway between them.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .agreement import frame_areas, match_paths
from .geometry import PathShape, arc_fractions, point_at_fraction
from .labels import KEYFRAME_SOURCES, MAX_POINTS, FrameLabel, Labels, PathLabel


def mean_path(a: PathLabel, b: PathLabel, size_wh: tuple[int, int] | None = None) -> PathLabel:
    """Halfway between two lines of one path, points matched by arc length.

    Each line is sampled at every point's fraction of its own length and of the other's
    (so neither line's bends are cut short) and the two samples at each fraction averaged.
    Where that makes more than :data:`MAX_POINTS` points, the line is refitted with that
    many (:func:`fit_line`). Symmetric in A and B; ``size_wh`` keeps the points inside the
    frame. A mean of two keyframe lines is a person's line (``manual``), of anything else
    ``blended``. Widths: their mean where both have one.
    """
    t = np.union1d(arc_fractions(a.xy), arc_fractions(b.xy))
    xy = fit_line(0.5 * (point_at_fraction(a.xy, t) + point_at_fraction(b.xy, t)))
    if size_wh is not None:
        xy = np.clip(xy, 0, (size_wh[0] - 1, size_wh[1] - 1))
    both = a.source in KEYFRAME_SOURCES and b.source in KEYFRAME_SOURCES
    widths = [w for w in (a.width, b.width) if w is not None]
    width = float(np.mean(widths)) if widths else None
    return PathLabel.from_xy(xy, None, "manual" if both else "blended", width)


def simplify_line(xy: np.ndarray, n: int = MAX_POINTS) -> np.ndarray:
    """``n`` of the points of ``xy`` (its ends among them), chosen top down as
    Douglas–Peucker does: the point farthest from the chord of the piece it lies in next."""
    line = np.asarray(xy, float).reshape(-1, 2)
    if len(line) <= n:
        return line
    keep = [0, len(line) - 1]
    while len(keep) < n:
        keep.sort()
        best, at = -1.0, None
        for i, j in zip(keep[:-1], keep[1:], strict=True):
            if j - i < 2:
                continue
            p, chord, inner = line[i], line[j] - line[i], line[i + 1 : j]
            length = max(float(np.hypot(*chord)), 1e-9)
            d = np.abs(chord[0] * (inner - p)[:, 1] - chord[1] * (inner - p)[:, 0]) / length
            k = int(d.argmax())
            if d[k] > best:
                best, at = float(d[k]), i + 1 + k
        if at is None:
            break
        keep.append(at)
    return line[sorted(keep)]


def fit_line(xy: np.ndarray, n: int = MAX_POINTS, samples: int = 200) -> np.ndarray:
    """A line of at most ``n`` points that follows the line ``xy`` (of any number): its
    ends kept, its inner points where :func:`simplify_line` puts them along it but moved by
    least squares so that the chords straddle the line's bends instead of cutting them (a
    piecewise-linear fit at ``samples`` spots along it). Falls back to the simplified
    points where the fit does not follow the line better."""
    line = np.asarray(xy, float).reshape(-1, 2)
    if len(line) <= n:
        return line
    simple = simplify_line(line, n)
    frac = arc_fractions(line)
    knots = np.array([frac[int(np.argmin(np.hypot(*(line - p).T)))] for p in simple])
    if np.any(np.diff(knots) < 1e-6):
        return simple
    t = np.linspace(0.0, 1.0, samples)
    target = point_at_fraction(line, t)
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    u = (t - knots[seg]) / (knots[seg + 1] - knots[seg])
    weights = np.zeros((samples, len(knots)))
    weights[np.arange(samples), seg] = 1 - u
    weights[np.arange(samples), seg + 1] += u
    fitted = simple.copy()
    rhs = target - np.outer(weights[:, 0], simple[0]) - np.outer(weights[:, -1], simple[-1])
    fitted[1:-1] = np.linalg.lstsq(weights[:, 1:-1], rhs, rcond=None)[0]

    def error(v: np.ndarray) -> float:
        return float(np.sum((weights @ v - target) ** 2))

    return fitted if np.all(np.isfinite(fitted)) and error(fitted) <= error(simple) else simple


def mean_frame(a: FrameLabel | None, b: FrameLabel | None, shape: PathShape) -> FrameLabel | None:
    """The mean of two annotators' paths of one frame.

    Paths are paired by the overlap of their polygons (:func:`match_paths`); a pair gives
    its :func:`mean_path` in A's path number, a path only one annotator drew is kept as it
    is (A's in its number; B's in its own where free, else after the rest). One side
    unlabeled: the other side. Neither: None.
    """
    if a is None or not a.drawn:
        return b if b is not None and b.drawn else None
    if b is None or not b.drawn:
        return a
    pa, pb = list(a.paths), list(b.paths)
    out: dict[int, PathLabel] = {}
    lone_b: list[PathLabel] = []
    for m in match_paths([p.xy for p in pa], [q.xy for q in pb], shape):
        if m.a is not None and m.b is not None:
            out[m.a] = mean_path(pa[m.a], pb[m.b], shape.size_wh)
        elif m.a is not None:
            out[m.a] = pa[m.a]
        else:
            assert m.b is not None
            if m.b in out or m.b < len(pa) and len(pa[m.b]):
                lone_b.append(pb[m.b])
            else:
                out[m.b] = pb[m.b]
    for p in lone_b:
        out[max(out) + 1] = p
    return FrameLabel.placed(out.get(i) for i in range(max(out) + 1))


def frame_ious(la: Labels, lb: Labels, shape: PathShape) -> dict[int, float]:
    """The IoU of A's and B's polygons on every frame either labeled (0 where only one
    did), at ``shape``'s width and horizon, as ``tuilabel agree`` scores frames."""
    frames = sorted(set(la.frames) | set(lb.frames))
    data = [
        (
            [p.xy for p in la.frames[f].paths] if f in la else [],
            [p.xy for p in lb.frames[f].paths] if f in lb else [],
        )
        for f in frames
    ]
    if not frames:
        return {}
    areas = frame_areas(data, [shape.max_width], shape.size_wh, shape.horizon)
    iou = areas.iou("zero")[:, 0]
    return {f: float(v) for f, v in zip(frames, iou, strict=True)}


def worst_first(ious: dict[int, float]) -> list[int]:
    """Frames in order of rising IoU (the worst first; ties by frame number)."""
    return sorted(ious, key=lambda f: (ious[f], f))


def consensus_start(
    la: Labels,
    lb: Labels,
    out: Labels,
    ious: dict[int, float],
    below: float,
    shape: PathShape,
) -> tuple[dict[int, FrameLabel | None], dict[int, str | None]]:
    """What a consensus file needs so that it covers every frame A or B labeled: the edits
    and the decisions to commit over ``out`` (a new file, or one being resumed).

    A frame ``out`` lacks gets the mean line; it is decided ``auto`` where A and B agree
    (IoU >= ``below``), else left undecided (the mean stands until a person decides). A
    frame decided ``auto`` or undecided before is decided again by this threshold; frames a
    person decided stay as they are.
    """
    edits: dict[int, FrameLabel | None] = {}
    decided: dict[int, str | None] = {}
    for f in sorted(ious):
        how = "auto" if ious[f] >= below else None
        if f not in out:
            mean = mean_frame(la.get(f), lb.get(f), shape)
            if mean is None:
                continue
            edits[f] = mean
            decided[f] = how
        elif out.decided.get(f) in (None, "auto") and out.decided.get(f) != how:
            decided[f] = how
    return edits, decided


def undecided(order: Iterable[int], out: Labels) -> list[int]:
    """Frames of ``order`` (worst first) not yet decided in ``out``."""
    return [f for f in order if f not in out.decided]
