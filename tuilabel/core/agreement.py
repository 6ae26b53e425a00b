"""Agreement between two annotators: IoU of their path polygons, for many widths at once.

The path polygon (see :mod:`tuilabel.core.geometry`) is fixed by the centre line and the width
profile ``w(y) = max_width * (y - horizon)/(height - horizon)``. Where a line is monotonic in
y, every row crosses its polygon in one interval ``[xc(y) - w(y)/2, xc(y) + w(y)/2]`` whose
ends are linear in y between vertex heights. So areas integrate exactly, row interval by row
interval, in closed form — vectorised over frames and widths, with no polygon built:

* between the sorted vertex heights of both lines (and the horizon), split once more where
  the two centre lines cross, everything is linear in y;
* both intervals have the same half-width ``max_width * g(y)``, so without clipping
  ``|A ∩ B| = max(0, 2 max_width g - |xcA - xcB|)`` and ``|A| = 2 max_width g``, which
  integrate in closed form; a frame is unclipped up to a width it can compute;
* where the frame's sides clip an interval, the integrands are piecewise linear with kinks at
  known crossings: they are summed exactly with the trapezoid rule between all of them.

Frames whose lines fold back in y, or that hold more than one path, take a general route,
frame by frame: each line is split into monotonic pieces, and on every band the polygon's
cross-section is a union of equal-width intervals — again integrated exactly.
:func:`shapely_areas` is the independent reference the tests compare with.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from .geometry import PathShape, frame_polygon, path_polygon

Paths = Sequence[np.ndarray]  # the (N, 2) centre lines of one frame


@dataclass(frozen=True)
class FrameAreas:
    """Per frame and width: the two polygons' areas and their intersection (source px²)."""

    area_a: np.ndarray  # (F, W)
    area_b: np.ndarray
    inter: np.ndarray

    @property
    def union(self) -> np.ndarray:
        return self.area_a + self.area_b - self.inter

    def iou(self, empty: str = "zero") -> np.ndarray:
        """IoU per frame and width; where the union is empty: 0 (``zero``) or NaN (``skip``)."""
        union = self.union
        with np.errstate(invalid="ignore", divide="ignore"):
            iou = np.where(union > 1e-9, self.inter / np.where(union > 1e-9, union, 1), 0.0)
        if empty == "skip":
            iou = np.where(union > 1e-9, iou, np.nan)
        return iou


def _monotonic(pts: np.ndarray) -> bool:
    dy = np.diff(pts[:, 1])
    return bool(np.all(dy <= 0) or np.all(dy >= 0))


def shapely_areas(a: Paths, b: Paths, shape: PathShape) -> tuple[float, float, float]:
    """Reference: the areas by exact polygon operations (one frame, one width)."""
    pa, pb = frame_polygon(list(a), shape), frame_polygon(list(b), shape)
    return pa.area, pb.area, shapely.intersection(pa, pb).area


def frame_areas(
    frames: Sequence[tuple[Paths, Paths]],
    widths: Sequence[float],
    size_wh: tuple[int, int],
    horizon: float,
    chunk: int = 4096,
) -> FrameAreas:
    """Areas of A's and B's polygons and of their intersection, for every frame and width."""
    widths = np.asarray(widths, dtype=float)
    n = len(frames)
    out = [np.zeros((n, len(widths))) for _ in range(3)]
    fast, slow = [], []
    for i, (a, b) in enumerate(frames):
        a = [np.asarray(p, float).reshape(-1, 2) for p in a if len(p)]
        b = [np.asarray(p, float).reshape(-1, 2) for p in b if len(p)]
        if len(a) <= 1 and len(b) <= 1 and all(_monotonic(p) for p in a + b):
            fast.append((i, a[0] if a else None, b[0] if b else None))
        else:
            slow.append((i, a, b))
    for start in range(0, len(fast), chunk):
        part = fast[start : start + chunk]
        idx = np.array([i for i, _, _ in part])
        res = _fast_areas(
            [p for _, p, _ in part], [q for _, _, q in part], widths, size_wh, horizon
        )
        for k in range(3):
            out[k][idx] = res[k]
    for i, a, b in slow:
        out[0][i], out[1][i], out[2][i] = _general_areas(a, b, widths, size_wh, horizon)
    return FrameAreas(*out)


def _monotone_pieces(p: np.ndarray) -> list[np.ndarray]:
    """Split a polyline where it turns back in y: each piece is monotonic."""
    if len(p) < 2:
        return []
    pieces, start, sign = [], 0, 0
    for i in range(1, len(p)):
        d = np.sign(p[i, 1] - p[i - 1, 1])
        if d != 0 and sign != 0 and d != sign:
            pieces.append(p[start:i])
            start = i - 1
            sign = d
        elif d != 0:
            sign = d
    pieces.append(p[start:])
    return [q if q[0, 1] <= q[-1, 1] else q[::-1] for q in pieces if len(q) >= 2]


def _union_integral(c0, c1, cov, dy, g0, g1, widths, w_img):
    """∫ over the bands of the length of the union of equal-width intervals.

    ``c0``/``c1`` (P, K): the interval centres at each band's ends, ``cov`` which exist; the
    centres keep their order within a band (bands are split where they cross). Half-width
    is ``mw * g``. Exact: closed form where no interval leaves [0, W], else trapezoids
    between all the kinks.
    """
    n_w = len(widths)
    total = np.zeros(n_w)
    mid = (c0 + c1) / 2
    for k in range(c0.shape[1]):
        if dy[k] <= 0 or not cov[:, k].any():
            continue
        order = np.argsort(np.where(cov[:, k], mid[:, k], np.inf))[: int(cov[:, k].sum())]
        a0, a1 = c0[order, k], c1[order, k]
        h0, h1 = widths * g0[k], widths * g1[k]  # (W,)
        clipped = (
            (a0.min() - h0 < 0)
            | (a1.min() - h1 < 0)
            | (a0.max() + h0 > w_img)
            | (a1.max() + h1 > w_img)
        )
        # Unclipped: union = 2h + Σ min(2h, gap) = m 2h - Σ max(0, 2h - gap).
        m = len(order)
        val = m * dy[k] * (h0 + h1)
        if m > 1:
            gap0, gap1 = np.diff(a0)[:, None], np.diff(a1)[:, None]
            val = val - _pos_integral(2 * h0[None] - gap0, 2 * h1[None] - gap1, dy[k]).sum(0)
        if clipped.any():
            val = np.where(clipped, _clipped_union(a0, a1, h0, h1, dy[k], w_img), val)
        total += val
    return total


def _clipped_union(a0, a1, h0, h1, dy, w_img):
    """Union length of clipped equal-width intervals, integrated by trapezoids between kinks
    (per width)."""
    W = float(w_img)
    # Candidate kinks, per width: centre ± h reaching 0 or W, and neighbouring gaps = 2h.
    fs = [(a0 - s * h0[:, None], a1 - s * h1[:, None], c) for s in (1, -1) for c in (0.0, W)]
    ts = [np.zeros((len(h0), 1)), np.ones((len(h0), 1))]
    for f0, f1, c in fs:
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (c - f0) / (f1 - f0)
        ts.append(np.where((t > 0) & (t < 1), t, 0.0))
    if len(a0) > 1:
        g0, g1 = np.diff(a0)[None] - 2 * h0[:, None], np.diff(a1)[None] - 2 * h1[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = -g0 / (g1 - g0)
        ts.append(np.where((t > 0) & (t < 1), t, 0.0))
    t = np.sort(np.concatenate(ts, axis=1), axis=1)  # (W, T)
    c = a0[None, None, :] + t[..., None] * (a1 - a0)[None, None, :]  # (W, T, m)
    h = (h0[:, None] + t * (h1 - h0)[:, None])[..., None]
    lo, hi = np.clip(c - h, 0, W), np.clip(c + h, 0, W)
    prev = np.concatenate([np.full(hi[..., :1].shape, -np.inf), hi[..., :-1]], axis=-1)
    length = np.maximum(0, hi - np.maximum(lo, prev)).sum(-1)  # (W, T)
    return ((length[:, 1:] + length[:, :-1]) / 2 * np.diff(t, axis=1)).sum(1) * dy


def _general_areas(a: list[np.ndarray], b: list[np.ndarray], widths, size_wh, horizon):
    """Exact areas for any frame (lines that fold back, several paths): each line is split
    into monotonic pieces; on every band between vertex heights (and where two pieces'
    centres cross) the polygon's cross-section is a union of equal-width intervals."""
    w_img, h_img = size_wh
    lo, hi = max(horizon, 0.0), float(h_img)
    pa = [q for p in a for q in _monotone_pieces(p)]
    pb = [q for p in b for q in _monotone_pieces(p)]
    pieces = pa + pb
    zero = np.zeros(len(widths))
    if not pieces:
        return zero, zero, zero
    knots = np.unique(np.clip(np.concatenate([q[:, 1] for q in pieces] + [[lo, hi]]), lo, hi))

    def centres(ks):
        y0, y1 = ks[:-1], ks[1:]
        mid = (y0 + y1) / 2
        c0 = np.zeros((len(pieces), len(mid)))
        c1 = np.zeros_like(c0)
        cov = np.zeros_like(c0, bool)
        for i, q in enumerate(pieces):
            seg = np.searchsorted(q[:, 1], mid, side="right") - 1
            ok = (seg >= 0) & (seg < len(q) - 1)
            seg = np.clip(seg, 0, len(q) - 2)
            ya, yb, xa, xb = q[seg, 1], q[seg + 1, 1], q[seg, 0], q[seg + 1, 0]
            slope = np.where(yb > ya, (xb - xa) / np.where(yb > ya, yb - ya, 1), 0.0)
            c0[i], c1[i], cov[i] = xa + (y0 - ya) * slope, xa + (y1 - ya) * slope, ok
        return c0, c1, cov

    c0, c1, cov = centres(knots)
    # Split the bands where two pieces' centres cross, so that their order is fixed.
    extra = []
    for i in range(len(pieces)):
        for j in range(i + 1, len(pieces)):
            d0, d1 = c0[i] - c0[j], c1[i] - c1[j]
            x = cov[i] & cov[j] & (d0 * d1 < 0)
            t = d0[x] / (d0[x] - d1[x])
            extra.append(knots[:-1][x] + t * np.diff(knots)[x])
    if extra and sum(len(e) for e in extra):
        knots = np.unique(np.concatenate([knots, *extra]))
        c0, c1, cov = centres(knots)
    dy = np.diff(knots)
    g0 = (knots[:-1] - horizon) / (2 * (h_img - horizon))
    g1 = (knots[1:] - horizon) / (2 * (h_img - horizon))
    widths = np.asarray(widths, float)
    na = len(pa)
    area_a = _union_integral(c0[:na], c1[:na], cov[:na], dy, g0, g1, widths, w_img)
    area_b = _union_integral(c0[na:], c1[na:], cov[na:], dy, g0, g1, widths, w_img)
    area_u = _union_integral(c0, c1, cov, dy, g0, g1, widths, w_img)
    return area_a, area_b, np.maximum(0.0, area_a + area_b - area_u)


def _pad(paths: list[np.ndarray | None], p_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Knot heights (ascending, +inf padded), x at them, and the count, per frame."""
    f = len(paths)
    ys = np.full((f, p_max), np.inf)
    xs = np.zeros((f, p_max))
    count = np.zeros(f, int)
    for i, p in enumerate(paths):
        if p is None or len(p) < 2:
            continue
        if p[0, 1] > p[-1, 1]:
            p = p[::-1]
        k = len(p)
        ys[i, :k], xs[i, :k], count[i] = p[:, 1], p[:, 0], k
    return ys, xs, count


def _line_at(ys, xs, count, mid, y0, y1):
    """For each interval (midpoint ``mid``): the segment of the line under it, evaluated at
    the interval's ends; and whether the line covers the interval at all."""
    seg = (ys[:, None, :] <= mid[:, :, None]).sum(-1) - 1  # (F, I)
    covered = (seg >= 0) & (seg < count[:, None] - 1)
    seg = np.clip(seg, 0, np.maximum(count[:, None] - 2, 0))
    ya = np.take_along_axis(ys, seg, 1)
    yb = np.take_along_axis(ys, seg + 1, 1)
    xa = np.take_along_axis(xs, seg, 1)
    xb = np.take_along_axis(xs, seg + 1, 1)
    ya = np.where(covered, ya, 0.0)
    ok = covered & (yb > ya)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(ok, (xb - xa) / np.where(ok, yb - ya, 1), 0.0)
    return xa + (y0 - ya) * slope, xa + (y1 - ya) * slope, covered


def _fast_areas(pa, pb, widths, size_wh, horizon):
    w_img, h_img = size_wh
    lo, hi = max(horizon, 0.0), float(h_img)
    p_max = max(2, max((len(p) for p in pa + pb if p is not None), default=2))
    ya, xa, na = _pad(pa, p_max)
    yb, xb, nb = _pad(pb, p_max)
    f = len(pa)
    knots = np.concatenate([ya, yb, np.full((f, 2), [lo, hi])], axis=1)
    knots = np.sort(np.clip(np.where(np.isfinite(knots), knots, hi), lo, hi), axis=1)
    y0, y1 = knots[:, :-1], knots[:, 1:]
    mid = (y0 + y1) / 2
    a0, a1, ca = _line_at(ya, xa, na, mid, y0, y1)
    b0, b1, cb = _line_at(yb, xb, nb, mid, y0, y1)
    # Split each interval where the centre lines cross, so that |xcA - xcB| is linear.
    d0, d1 = a0 - b0, a1 - b1
    cross = ca & cb & (d0 * d1 < 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(cross, d0 / np.where(cross, d0 - d1, 1), 1.0)
    ys_ = y0 + t * (y1 - y0)
    am, bm = a0 + t * (a1 - a0), b0 + t * (b1 - b0)

    # Sub-intervals: (F, 2I) arrays of end values.
    def both(first, second):
        return np.concatenate([first, second], axis=1)

    s0, s1 = both(y0, ys_), both(ys_, y1)
    xa0, xa1 = both(a0, am), both(am, a1)
    xb0, xb1 = both(b0, bm), both(bm, b1)
    cova, covb = both(ca, ca), both(cb, cb)
    dy = s1 - s0
    g0 = (s0 - horizon) / (2 * (h_img - horizon))
    g1 = (s1 - horizon) / (2 * (h_img - horizon))
    # Unclipped closed forms (per unit max width for the single areas).
    unit_a = (cova * dy * (g0 + g1)).sum(1)  # area of A per unit max width
    unit_b = (covb * dy * (g0 + g1)).sum(1)
    mw = widths[None, None, :]
    dd0, dd1 = np.abs(xa0 - xb0)[..., None], np.abs(xa1 - xb1)[..., None]
    h0 = 2 * mw * g0[..., None] - dd0
    h1 = 2 * mw * g1[..., None] - dd1
    inter = _pos_integral(h0, h1, dy[..., None]) * (cova & covb)[..., None]
    area_a = unit_a[:, None] * widths[None, :]
    area_b = unit_b[:, None] * widths[None, :]
    inter = inter.sum(1)
    # Widths up to which no interval end leaves the frame: the closed forms are exact there.
    gg = np.concatenate([g0, g1], axis=1)
    safe = np.full(f, np.inf)
    for xs0, xs1, cov in ((xa0, xa1, cova), (xb0, xb1, covb)):
        xx = np.concatenate([xs0, xs1], axis=1)
        cc = np.concatenate([cov, cov], axis=1) & (gg > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.minimum(xx, w_img - xx) / np.where(gg > 0, gg, 1)
        safe = np.minimum(safe, np.where(cc, room, np.inf).min(1))
    clipped = widths[None, :] > safe[:, None] + 1e-9
    if clipped.any():
        fi, wi = np.nonzero(clipped)
        ca_, cb_, ci_ = _clipped(
            s0[fi],
            dy[fi],
            g0[fi],
            g1[fi],
            xa0[fi],
            xa1[fi],
            xb0[fi],
            xb1[fi],
            cova[fi],
            covb[fi],
            widths[wi],
            w_img,
        )
        area_a[fi, wi], area_b[fi, wi], inter[fi, wi] = ca_, cb_, ci_
    return area_a, area_b, inter


def _pos_integral(h0, h1, dy):
    """∫ max(0, h) over an interval of length ``dy`` where h goes linearly from h0 to h1."""
    p0, p1 = np.maximum(h0, 0), np.maximum(h1, 0)
    both_pos = (h0 >= 0) & (h1 >= 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mixed = (p0**2 + p1**2) / (2 * (np.abs(h0) + np.abs(h1)))
    return dy * np.where(both_pos, (h0 + h1) / 2, np.where((p0 + p1) > 0, mixed, 0.0))


def _clipped(s0, dy, g0, g1, xa0, xa1, xb0, xb1, cova, covb, mw, w_img):
    """Exact areas where the frame's sides clip: trapezoids between all the kinks.

    Arrays are (M, I): one row per clipped (frame, width) pair, ``mw`` (M,).
    """
    mw = mw[:, None]
    la0, la1, ra0, ra1 = xa0 - mw * g0, xa1 - mw * g1, xa0 + mw * g0, xa1 + mw * g1
    lb0, lb1, rb0, rb1 = xb0 - mw * g0, xb1 - mw * g1, xb0 + mw * g0, xb1 + mw * g1
    a_right = xa0 + xa1 >= xb0 + xb1  # A right of B (the lines do not cross in here)
    u0, u1 = np.where(a_right, rb0, ra0), np.where(a_right, rb1, ra1)  # min(RA, RB)
    v0, v1 = np.where(a_right, la0, lb0), np.where(a_right, la1, lb1)  # max(LA, LB)
    W = float(w_img)
    pairs = [
        (ra0, ra1, W),
        (la0, la1, 0.0),
        (ra0, ra1, 0.0),
        (la0, la1, W),
        (rb0, rb1, W),
        (lb0, lb1, 0.0),
        (rb0, rb1, 0.0),
        (lb0, lb1, W),
        (u0, u1, W),
        (v0, v1, 0.0),
        (u0, u1, 0.0),
        (v0, v1, W),
    ]
    ts = [np.zeros_like(dy), np.ones_like(dy)]
    for f0, f1, c in pairs:
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (c - f0) / (f1 - f0)
        ts.append(np.where((t > 0) & (t < 1), t, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (v0 - u0) / ((u1 - u0) - (v1 - v0))
    ts.append(np.where((t > 0) & (t < 1), t, 0.0))
    t = np.sort(np.stack(ts, axis=-1), axis=-1)  # (M, I, K)

    def at(f0, f1):
        return f0[..., None] + t * (f1 - f0)[..., None]

    la, ra, lb, rb = at(la0, la1), at(ra0, ra1), at(lb0, lb1), at(rb0, rb1)
    u, v = at(u0, u1), at(v0, v1)
    len_a = np.maximum(0, np.minimum(ra, W) - np.maximum(la, 0))
    len_b = np.maximum(0, np.minimum(rb, W) - np.maximum(lb, 0))
    len_i = np.maximum(0, np.minimum(u, W) - np.maximum(v, 0))

    def integrate(f):
        return ((f[..., 1:] + f[..., :-1]) / 2 * np.diff(t, axis=-1)).sum(-1) * dy

    return (
        (integrate(len_a) * cova).sum(1),
        (integrate(len_b) * covb).sum(1),
        (integrate(len_i) * (cova & covb)).sum(1),
    )


# --------------------------------------------------------------------------- per path


@dataclass(frozen=True)
class PathMatch:
    """One of A's paths of a frame paired with one of B's (an index None: unpaired)."""

    a: int | None
    b: int | None
    iou: float  # 0 for an unpaired path


#: Above this many paths on one side, pairing is greedy (best overlap first), not exhaustive.
EXHAUSTIVE_PATHS = 6


def match_paths(a: Paths, b: Paths, shape: PathShape) -> list[PathMatch]:
    """A's and B's paths of one frame paired by the overlap of their polygons: the one-to-one
    pairing with the largest total IoU, pairs that do not overlap left unpaired (each such
    path scores 0). In A's order, then B's unpaired paths."""
    from itertools import permutations

    # Path numbers are kept; a path with no points here (ended before this frame) is none.
    ia = [i for i, p in enumerate(a) if len(p)]
    ib = [j for j, q in enumerate(b) if len(q)]
    pa = [path_polygon(np.asarray(a[i], float).reshape(-1, 2), shape) for i in ia]
    pb = [path_polygon(np.asarray(b[j], float).reshape(-1, 2), shape) for j in ib]
    iou = np.zeros((len(pa), len(pb)))
    for i, x in enumerate(pa):
        for j, y in enumerate(pb):
            if x.is_empty or y.is_empty:
                continue
            inter = shapely.intersection(x, y).area
            if inter > 0:
                iou[i, j] = inter / (x.area + y.area - inter)
    pairs: dict[int, int] = {}
    if len(pa) and len(pb):
        if max(len(pa), len(pb)) <= EXHAUSTIVE_PATHS:
            best = -1.0
            if len(pa) <= len(pb):
                for perm in permutations(range(len(pb)), len(pa)):
                    total = iou[np.arange(len(pa)), perm].sum()
                    if total > best:
                        best, pairs = total, dict(enumerate(perm))
            else:
                for perm in permutations(range(len(pa)), len(pb)):
                    total = iou[perm, np.arange(len(pb))].sum()
                    if total > best:
                        best, pairs = total, {i: j for j, i in enumerate(perm)}
        else:
            order = np.dstack(np.unravel_index(np.argsort(-iou, axis=None), iou.shape))[0]
            for i, j in order:
                if i not in pairs and j not in pairs.values():
                    pairs[int(i)] = int(j)
        pairs = {i: j for i, j in pairs.items() if iou[i, j] > 0}
    out = [
        PathMatch(ia[i], ib[pairs[i]], float(iou[i, pairs[i]]))
        if i in pairs
        else PathMatch(ia[i], None, 0.0)
        for i in range(len(pa))
    ]
    taken = set(pairs.values())
    out += [PathMatch(None, ib[j], 0.0) for j in range(len(pb)) if j not in taken]
    return out
