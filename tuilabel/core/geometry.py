"""The path polygon: a band around the centre line, widest at the bottom of the image.

Width at row y (thesis section 2.1)::

    w(y) = max_width * (y - horizon) / (height - horizon)   for y > horizon, else 0

The polygon of a path is the union of the quadrilaterals between consecutive points, each point
contributing the corners (x - w(y)/2, y) and (x + w(y)/2, y), clipped to the frame. A segment
that crosses the horizon is cut there, so the band narrows to nothing exactly at the horizon.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.geometry.base import BaseGeometry

#: Thesis reference frame: 1280x720, horizon row 150, max width 300 px.
REF_SIZE_WH = (1280, 720)
REF_HORIZON = 150.0
REF_MAX_WIDTH = 300.0


@dataclass(frozen=True)
class PathShape:
    """What turns a centre line into a polygon, in the video's source pixels."""

    size_wh: tuple[int, int]
    horizon: float
    max_width: float

    @classmethod
    def for_size(
        cls,
        size_wh: tuple[int, int],
        horizon: float | None = None,
        max_width: float | None = None,
    ) -> PathShape:
        """Thesis values (horizon 150, max width 300 at 1280x720) scaled to ``size_wh``.

        The horizon scales with the height, the width with the width.
        """
        w, h = size_wh
        if horizon is None:
            horizon = REF_HORIZON * h / REF_SIZE_WH[1]
        if max_width is None:
            max_width = REF_MAX_WIDTH * w / REF_SIZE_WH[0]
        return cls((int(w), int(h)), float(horizon), float(max_width))

    @property
    def height(self) -> int:
        return self.size_wh[1]


def width_at(y: np.ndarray | float, max_width: float, horizon: float, height: float) -> np.ndarray:
    """Path width w(y) at image row(s) ``y``; 0 at and above the horizon."""
    y = np.asarray(y, dtype=float)
    return np.where(y > horizon, max_width * (y - horizon) / (height - horizon), 0.0)


def path_quads(points_xy: np.ndarray, shape: PathShape) -> list[np.ndarray]:
    """The quadrilaterals (4x2 arrays, counter-clockwise in image terms) between points.

    Segments wholly at or above the horizon give nothing; a segment crossing it ends there.
    Quads are not clipped to the frame.
    """
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    quads: list[np.ndarray] = []
    hz = shape.horizon
    for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:], strict=True):
        if y0 <= hz and y1 <= hz:
            continue
        # Cut the part of the segment above the horizon.
        if y1 < hz:
            t = (y0 - hz) / (y0 - y1)
            x1, y1 = x0 + t * (x1 - x0), hz
        elif y0 < hz:
            t = (y1 - hz) / (y1 - y0)
            x0, y0 = x1 + t * (x0 - x1), hz
        w0, w1 = width_at([y0, y1], shape.max_width, hz, shape.height) / 2.0
        quads.append(
            np.array([[x0 - w0, y0], [x0 + w0, y0], [x1 + w1, y1], [x1 - w1, y1]], dtype=float)
        )
    return quads


def path_polygon(points_xy: np.ndarray, shape: PathShape) -> BaseGeometry:
    """The path polygon of one centre line, clipped to the frame (may be empty)."""
    # Top and bottom edges of each quad are horizontal and its sides never cross, so every
    # quad is a simple (convex) polygon; a horizontal segment gives a zero-area one.
    quads = [q for q in map(Polygon, path_quads(points_xy, shape)) if q.area > 0]
    if not quads:
        return Polygon()
    w, h = shape.size_wh
    return shapely.union_all(quads).intersection(box(0, 0, w, h))


def frame_polygon(paths_xy: list[np.ndarray], shape: PathShape) -> BaseGeometry:
    """The union of the polygons of all paths of a frame."""
    polys = [path_polygon(p, shape) for p in paths_xy]
    polys = [p for p in polys if not p.is_empty]
    return shapely.union_all(polys) if polys else Polygon()


def rasterize(
    paths_xy: list[np.ndarray],
    shape: PathShape,
    out_wh: tuple[int, int] | None = None,
) -> np.ndarray:
    """A binary mask (uint8, 255 inside the path polygon) at ``out_wh`` (default: source size).

    Each quad is convex, so the union is drawn as the OR of convex fills, with 8 bits of
    sub-pixel precision; a pixel is inside when its centre is.
    """
    w, h = shape.size_wh
    ow, oh = out_wh if out_wh is not None else (w, h)
    mask = np.zeros((oh, ow), dtype=np.uint8)
    sx, sy = ow / w, oh / h
    shift = 8
    for pts in paths_xy:
        for q in path_quads(pts, shape):
            # Pixel (i, j) covers [i, i+1) x [j, j+1); OpenCV fills by pixel centre at
            # integer coordinates, hence the half-pixel offset.
            qs = (q * (sx, sy) - 0.5) * (1 << shift)
            cv2.fillConvexPoly(mask, np.round(qs).astype(np.int32), 255, cv2.LINE_8, shift)
    return mask


def polygon_area(paths_xy: list[np.ndarray], shape: PathShape) -> float:
    """Exact area of the frame's path polygon in source pixels."""
    return float(frame_polygon(paths_xy, shape).area)


@dataclass(frozen=True)
class PixelScale:
    """Pixel <-> metre conversion from one measured reference on the ground plane.

    ``pixels_per_metre`` was measured at image row ``at_row`` (for example a tape measure of
    known length lying across the path). On a flat ground plane seen by a level camera the
    scale falls linearly to zero at the horizon, just as the path width does.
    """

    pixels_per_metre: float
    at_row: float
    horizon: float

    def pixels_per_metre_at(self, y: float | np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        k = (y - self.horizon) / (self.at_row - self.horizon)
        return np.where(y > self.horizon, self.pixels_per_metre * k, 0.0)

    def to_metres(self, pixels: float | np.ndarray, y: float | np.ndarray) -> np.ndarray:
        """A horizontal length in pixels at row ``y``, in metres (inf at/above the horizon)."""
        ppm = self.pixels_per_metre_at(y)
        with np.errstate(divide="ignore"):
            return np.where(ppm > 0, np.asarray(pixels, float) / np.where(ppm > 0, ppm, 1), np.inf)

    def to_pixels(self, metres: float | np.ndarray, y: float | np.ndarray) -> np.ndarray:
        return np.asarray(metres, float) * self.pixels_per_metre_at(y)


#: Points a fresh line is spaced for when it has a single point: the bottom-to-horizon
#: height divided into this many steps.
EXTEND_STEPS = 7
MAX_TURN = np.pi / 6  # the most the extended line may turn per point


def extend_line(points_xy: np.ndarray, shape: PathShape) -> np.ndarray | None:
    """Where the next point of a centre line probably is: the line continued beyond its last
    point (the labeler's extend key), or None when it already reaches the horizon.

    One point: straight up by 1/EXTEND_STEPS of its height above the horizon. Two: along the
    last segment, the same length again. Three or more: the last segment turned by the turn
    between the last two segments (constant curvature, at most 30 degrees) and scaled by the
    ratio of their lengths (0.75..1.25), so a bend or a perspective narrowing carries on.
    A point that would pass the horizon stops on it; the result is clamped to the frame.
    """
    p = np.asarray(points_xy, float).reshape(-1, 2)
    if len(p) == 0:
        raise ValueError("extend_line needs at least one point")
    hz = shape.horizon
    last = p[-1]
    if last[1] <= hz + 1:
        return None
    if len(p) == 1:
        step = np.array([0.0, -max(4.0, (last[1] - hz) / EXTEND_STEPS)])
    else:
        step = last - p[-2]
        length = float(np.hypot(*step))
        if length < 1e-9:
            return None
        if len(p) >= 3:
            before = p[-2] - p[-3]
            before_len = float(np.hypot(*before))
            if before_len > 1e-9:
                turn = np.arctan2(step[1], step[0]) - np.arctan2(before[1], before[0])
                turn = float(np.clip((turn + np.pi) % (2 * np.pi) - np.pi, -MAX_TURN, MAX_TURN))
                c, s = np.cos(turn), np.sin(turn)
                step = np.array([c * step[0] - s * step[1], s * step[0] + c * step[1]])
                step *= float(np.clip(length / before_len, 0.75, 1.25))
    nxt = last + step
    if nxt[1] < hz:  # stop on the horizon, along the step
        nxt = last + step * (last[1] - hz) / (last[1] - nxt[1]) if step[1] < 0 else nxt
    w, h = shape.size_wh
    nxt = np.array([np.clip(nxt[0], 0, w - 1), np.clip(nxt[1], hz, h - 1)])
    if np.hypot(*(nxt - last)) < 1.0:
        return None
    return nxt


@dataclass(frozen=True)
class Projection:
    """Points projected onto a polyline: for each point, the nearest spot on the line."""

    closest: np.ndarray  # (N, 2)
    distance: np.ndarray  # (N,)
    segment: np.ndarray  # (N,) index i of the segment (line points i, i+1)
    arc: np.ndarray  # (N,) arc length along the line from its first point


def project_to_polyline(points_xy: np.ndarray, line_xy: np.ndarray) -> Projection:
    """The nearest spot on the polyline ``line_xy`` (M >= 2 points) to each of ``points_xy``."""
    p = np.asarray(points_xy, float).reshape(-1, 2)
    line = np.asarray(line_xy, float).reshape(-1, 2)
    if len(line) < 2:
        raise ValueError("a line needs two points to have a segment")
    a, ab = line[:-1], np.diff(line, axis=0)
    seg_len = np.linalg.norm(ab, axis=1)
    t = (p[:, None, :] - a[None]) * ab[None]
    t = np.clip(t.sum(-1) / np.maximum((ab**2).sum(1), 1e-12)[None], 0, 1)
    near = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(p[:, None, :] - near, axis=-1)
    j = d.argmin(axis=1)
    idx = np.arange(len(p))
    arc0 = np.concatenate([[0.0], np.cumsum(seg_len)])[:-1]
    return Projection(near[idx, j], d[idx, j], j, arc0[j] + t[idx, j] * seg_len[j])


def nearest_segment(points_xy: np.ndarray, at: np.ndarray) -> int:
    """Index i of the segment (points i, i+1) of a line nearest the point ``at``."""
    return int(project_to_polyline(np.asarray(at)[None], points_xy).segment[0])


# --------------------------------------------------------------------------- lines


def arc_fractions(line_xy: np.ndarray) -> np.ndarray:
    """Each point's arc length from the first, as a fraction of the line's length (0 .. 1);
    a line of no length (one point, or all at one spot) gives 0, 1/(n-1), … evenly."""
    line = np.asarray(line_xy, float).reshape(-1, 2)
    if len(line) < 2:
        return np.zeros(len(line))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    if arc[-1] <= 1e-9:
        return np.linspace(0.0, 1.0, len(line))
    return arc / arc[-1]


def point_at_fraction(line_xy: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """The points at arc-length fractions ``t`` (0 = first point, 1 = last) along a line."""
    line = np.asarray(line_xy, float).reshape(-1, 2)
    t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, 1.0)
    if len(line) == 1:
        return np.repeat(line, len(t), axis=0)
    s = arc_fractions(line)
    return np.stack([np.interp(t, s, line[:, 0]), np.interp(t, s, line[:, 1])], axis=1)


def line_folds(line_xy: np.ndarray, max_turn_deg: float = 120.0) -> bool:
    """Whether a centre line doubles back on itself: a turn sharper than ``max_turn_deg``
    between consecutive segments, or two segments that cross (the points out of order)."""
    line = np.asarray(line_xy, float).reshape(-1, 2)
    if len(line) < 3:
        return False
    seg = np.diff(line, axis=0)
    n = np.linalg.norm(seg, axis=1)
    good = n > 1e-9
    u = seg[good] / n[good, None]
    if len(u) >= 2 and (np.sum(u[:-1] * u[1:], axis=1) < np.cos(np.radians(max_turn_deg))).any():
        return True
    return not shapely.LineString(line).is_simple
