"""Path polygon, width profile, masks and the metre scale, against hand-worked cases."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from tuilabel.core.geometry import (
    PathShape,
    PixelScale,
    extend_line,
    frame_polygon,
    nearest_segment,
    path_polygon,
    path_quads,
    polygon_area,
    rasterize,
    width_at,
)

THESIS = PathShape.for_size((1280, 720))  # horizon 150, max width 300


def test_thesis_defaults_scale_with_frame_size():
    assert (THESIS.horizon, THESIS.max_width) == (150.0, 300.0)
    half = PathShape.for_size((640, 360))
    assert (half.horizon, half.max_width) == (75.0, 150.0)


@pytest.mark.parametrize(
    ("y", "expected"),
    [(720, 300.0), (150, 0.0), (100, 0.0), (435, 150.0), (0, 0.0), (720 - 57, 270.0)],
)
def test_width_profile_is_linear_from_bottom_to_horizon(y, expected):
    assert width_at(y, 300, 150, 720) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("points", "area", "note"),
    [
        # Straight up the middle to the horizon: a triangle, base 300, height 570.
        ([(640, 720), (640, 150)], 0.5 * 300 * 570, "triangle"),
        # Up to mid-height: a trapezoid with widths 300 and 150 over 285 rows.
        ([(640, 720), (640, 435)], (300 + 150) / 2 * 285, "trapezoid"),
        # The same line beyond the horizon is cut there: still the triangle.
        ([(640, 720), (640, 50)], 0.5 * 300 * 570, "cut at horizon"),
        # A slanted straight line: shearing keeps the area of each horizontal slice.
        ([(400, 720), (900, 150)], 0.5 * 300 * 570, "shear"),
        # Along the left edge: half of the triangle lies outside the frame.
        ([(0, 720), (0, 150)], 0.25 * 300 * 570, "clipped at x=0"),
        # Wholly above the horizon: nothing.
        ([(640, 140), (700, 20)], 0.0, "above horizon"),
        # A single point has no polygon.
        ([(640, 700)], 0.0, "one point"),
    ],
)
def test_polygon_area_hand_worked(points, area, note):
    assert path_polygon(np.array(points, float), THESIS).area == pytest.approx(area, rel=1e-9), note


def test_polyline_area_is_sum_of_trapezoids_when_monotonic():
    pts = np.array([(640, 720), (600, 600), (660, 450), (640, 300)], float)
    # w(y) = 300 (y - 150) / 570, worked by hand: 300, 236.84, 157.89, 78.95.
    w = [300.0, 300 * 450 / 570, 300 * 300 / 570, 300 * 150 / 570]
    # Each segment's quad is a trapezoid (heights along y); monotonic in y: no overlaps
    # except along shared edges (zero area).
    expected = sum((w[i] + w[i + 1]) / 2 * (pts[i, 1] - pts[i + 1, 1]) for i in range(3))
    assert path_polygon(pts, THESIS).area == pytest.approx(expected, rel=1e-9)


def test_curving_back_line_is_union_not_sum():
    # The line goes up, then comes back down: the quads overlap, the union counts once.
    pts = np.array([(640, 700), (700, 400), (760, 650)], float)
    quads = [Polygon(q) for q in path_quads(pts, THESIS)]
    union = shapely.union_all(quads).area
    assert union < sum(q.area for q in quads)
    assert path_polygon(pts, THESIS).area == pytest.approx(union)
    assert path_polygon(pts, THESIS).is_valid


def test_polygon_matches_pixel_sampling_on_random_lines():
    rng = np.random.default_rng(7)
    ys, xs = np.mgrid[0:720:2, 0:1280:2]
    cx, cy = xs.ravel() + 1.0, ys.ravel() + 1.0  # centres of 2x2 blocks
    for _ in range(5):
        n = rng.integers(2, 10)
        pts = np.column_stack([rng.uniform(100, 1180, n), rng.uniform(160, 719, n)])
        poly = path_polygon(pts, THESIS)
        sampled = shapely.contains_xy(poly, cx, cy).sum() * 4.0
        assert sampled == pytest.approx(poly.area, rel=0.03, abs=400)


def test_frame_polygon_unions_paths():
    a = np.array([(400, 720), (400, 300)], float)
    b = np.array([(900, 720), (900, 300)], float)
    both = frame_polygon([a, b], THESIS).area
    assert both == pytest.approx(path_polygon(a, THESIS).area + path_polygon(b, THESIS).area)
    assert polygon_area([a, a], THESIS) == pytest.approx(path_polygon(a, THESIS).area)


def test_mask_agrees_with_polygon():
    pts = np.array([(640, 719), (600, 500), (700, 300), (650, 160)], float)
    poly = path_polygon(pts, THESIS)
    mask = rasterize([pts], THESIS)
    assert mask.shape == (720, 1280) and mask.dtype == np.uint8
    assert set(np.unique(mask)) == {0, 255}
    inside = mask > 0
    assert inside.sum() == pytest.approx(poly.area, rel=0.01)
    ys, xs = np.nonzero(inside)
    centres_in = shapely.contains_xy(poly, xs + 0.5, ys + 0.5)
    assert centres_in.mean() > 0.99  # filled pixels are pixels whose centre is inside


def test_mask_at_other_resolution_scales_area():
    pts = np.array([(640, 719), (640, 160)], float)
    full = (rasterize([pts], THESIS) > 0).sum()
    half = (rasterize([pts], THESIS, out_wh=(640, 360)) > 0).sum()
    assert half == pytest.approx(full / 4, rel=0.02)


def test_empty_mask_for_no_paths():
    assert rasterize([], THESIS).sum() == 0


def test_pixel_metre_scale_reproduces_thesis_tape_measure():
    # Thesis 2.4: a 1 m tape measured 351 px at the row where a 300-px-max path is 282 px
    # wide; so the path is 282/351 = 0.803 m wide there.
    y_tape = 150 + 282 / 300 * (720 - 150)
    assert width_at(y_tape, 300, 150, 720) == pytest.approx(282)
    scale = PixelScale(pixels_per_metre=351, at_row=y_tape, horizon=150)
    assert scale.to_metres(282, y_tape) == pytest.approx(0.803, abs=5e-4)
    # Perspective: at the bottom row the same 300-px width is the same 0.803 m.
    assert scale.to_metres(300, 720) == pytest.approx(282 / 351)
    assert scale.to_pixels(1.0, 720) == pytest.approx(351 * 300 / 282)
    assert np.isinf(scale.to_metres(10, 100))


# --------------------------------------------------------------------------- extend / insert


def test_extend_one_point_goes_straight_up_a_seventh_of_the_way_to_the_horizon():
    # (719 - 150) / 7 = 81.29 px above the bottom point.
    assert extend_line(np.array([[640.0, 719.0]]), THESIS) == pytest.approx([640.0, 637.714], 1e-4)


def test_extend_two_points_repeats_the_last_step():
    nxt = extend_line(np.array([[600.0, 700.0], [620.0, 640.0]]), THESIS)
    assert nxt == pytest.approx([640.0, 580.0])


def test_extend_carries_on_round_a_circle():
    # Points on a circle at equal angles: constant curvature, so the next point on the circle
    # (computed from the circle, not the line) is the prediction.
    c, r = np.array([400.0, 700.0]), 300.0
    ang = np.deg2rad([0, 12, 24, 36])
    on = c + r * np.column_stack([np.cos(ang), -np.sin(ang)])
    assert extend_line(on[:3], THESIS) == pytest.approx(on[3], abs=1e-6)


def test_extend_turns_at_most_thirty_degrees_and_keeps_the_length_ratio_bounded():
    # A right-angle turn between the last two segments: continued by 30 degrees only.
    p = np.array([[600.0, 700.0], [600.0, 600.0], [650.0, 600.0]])
    nxt = extend_line(p, THESIS)
    step = nxt - p[-1]
    assert np.degrees(np.arctan2(-step[1], step[0])) == pytest.approx(-30.0)
    assert np.hypot(*step) == pytest.approx(50.0 * 0.75)  # 50/100 clipped to 0.75


def test_extend_stops_on_the_horizon_and_then_refuses():
    nxt = extend_line(np.array([[640.0, 300.0], [640.0, 200.0]]), THESIS)
    assert nxt == pytest.approx([640.0, 150.0])
    assert extend_line(np.array([[640.0, 300.0], [640.0, 150.0]]), THESIS) is None


def test_extend_stays_inside_the_frame():
    nxt = extend_line(np.array([[1200.0, 700.0], [1260.0, 650.0]]), THESIS)
    assert nxt == pytest.approx([1279.0, 600.0])


def test_nearest_segment():
    line = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    assert nearest_segment(line, np.array([50.0, 10.0])) == 0
    assert nearest_segment(line, np.array([90.0, 60.0])) == 1
    with pytest.raises(ValueError):
        nearest_segment(line[:1], np.array([0.0, 0.0]))
