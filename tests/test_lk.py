"""The tiled pyramidal LK against OpenCV's own, against ground-truth flow, and known motion."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from conftest import known_motion_frames, known_positions, shared, trail_photo
from flow import opencv_lk, read_flo, sample

import tuilabel.core.lk as lk_module
from tuilabel.core.lk import Pyramid, TrackConfig, lk_track, lk_track_fb, lk_track_predicted

CFG = TrackConfig()
FLOW_PAIRS = [
    ("RubberWhale", "frame10.png", "frame11.png", "flow10.flo"),
    ("Dimetrodon", "frame10.png", "frame11.png", "flow10.flo"),
    ("sintel-alley-1", "frame_0001.png", "frame_0002.png", "frame_0001.flo"),
]


def _pair(name, a, b):
    d = shared("flow-gt", name)
    return cv2.imread(str(d / a), cv2.IMREAD_GRAYSCALE), cv2.imread(str(d / b), 0), d


def _features(gray, n=300):
    pts = cv2.goodFeaturesToTrack(gray, n, 0.01, 8)
    return np.rint(pts.reshape(-1, 2)).astype(float)


def _opencv(a, b, pts, cfg=CFG):
    return opencv_lk(a, b, pts, cfg)


@pytest.mark.parametrize("solve_on", ["chosen", "mosaics", "whole levels"])
@pytest.mark.parametrize(("name", "a", "b", "flo"), FLOW_PAIRS)
def test_tiled_lk_equals_opencv_full_frame_lk(name, a, b, flo, solve_on, monkeypatch):
    """Solved on mosaics of patches, on the whole pyramid levels (many points), or as
    lk_track chooses level by level: OpenCV's answer every way."""
    share = {"chosen": lk_module.DIRECT_SHARE, "mosaics": np.inf, "whole levels": 0.0}[solve_on]
    monkeypatch.setattr(lk_module, "DIRECT_SHARE", share)
    ga, gb, _ = _pair(name, a, b)
    pts = _features(ga)
    ours, ok = lk_track(Pyramid(ga, 3), Pyramid(gb, 3), pts, CFG)[:2]
    ref, st = _opencv(ga, gb, pts)
    both = ok & st
    d = np.linalg.norm(ours - ref, axis=1)[both]
    assert (ok == st).mean() >= 0.98
    assert np.median(d) < 0.005
    assert np.percentile(d, 95) < 0.1


@pytest.mark.parametrize(("name", "a", "b", "flo"), FLOW_PAIRS)
def test_end_point_error_against_ground_truth(name, a, b, flo):
    ga, gb, d = _pair(name, a, b)
    gt = read_flo(d / flo)
    pts = _features(ga)
    g = sample(gt, pts)
    valid = ~np.isnan(g).any(axis=1)
    res = lk_track_fb(Pyramid(ga, 3), Pyramid(gb, 3), pts, CFG)
    keep = valid & res.ok & (res.fb_error < CFG.fb_threshold)
    epe = np.linalg.norm(res.next_xy - pts - g, axis=1)[keep]
    assert keep.mean() > 0.7
    assert np.median(epe) < 0.15, f"{name}: median EPE {np.median(epe):.3f} px"


def test_tartanair_pair_forward_and_backward_flow():
    d = shared("flow-gt", "tartanair")
    for a, b, flo in [
        ("000380", "000381", "000380_000381_flow.npy"),
        ("000010", "000009", "000010_000009_flow.npy"),
    ]:
        ga = cv2.imread(str(d / f"{a}_left.png"), 0)
        gb = cv2.imread(str(d / f"{b}_left.png"), 0)
        gt = np.load(d / flo)
        pts = _features(ga)
        res = lk_track_fb(Pyramid(ga, 3), Pyramid(gb, 3), pts, CFG)
        keep = res.ok & (res.fb_error < CFG.fb_threshold)
        epe = np.linalg.norm(res.next_xy - pts - sample(gt, pts), axis=1)[keep]
        assert np.median(epe) < 0.5, f"{flo}: median EPE {np.median(epe):.3f}"


def test_known_subpixel_motion_and_zoom_on_a_trail_photo():
    photo = trail_photo()
    frames = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in known_motion_frames(photo, 12)]
    pts0 = _features(frames[0], 100)
    pts0 = pts0[(pts0[:, 0] > 40) & (pts0[:, 0] < 600) & (pts0[:, 1] > 40) & (pts0[:, 1] < 440)]
    pts, vel = pts0.copy(), None
    pyr = Pyramid(frames[0], 3)
    for k in range(1, 12):
        nxt_pyr = Pyramid(frames[k], 3)
        res = lk_track_fb(pyr, nxt_pyr, pts, CFG, vel)
        vel = res.next_xy - pts
        pts, pyr = res.next_xy, nxt_pyr
    truth = known_positions(pts0, 11, photo.shape[1::-1])
    err = np.linalg.norm(pts - truth, axis=1)
    assert np.median(err) < 0.15, np.median(err)
    assert np.percentile(err, 90) < 0.5


def test_prediction_gives_plain_lk_answers():
    photo = trail_photo()
    frames = [
        cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in known_motion_frames(photo, 3, shift=(3.3, 6.1))
    ]
    pts = _features(frames[1], 80)
    pts = pts[(pts[:, 1] > 30) & (pts[:, 1] < 450) & (pts[:, 0] > 30) & (pts[:, 0] < 610)]
    p1, p2 = Pyramid(frames[1], 3), Pyramid(frames[2], 3)
    plain = lk_track(p1, p2, pts, CFG)[0]
    velocity = np.tile([3.3, 6.1], (len(pts), 1)) + 0.4  # a slightly wrong prediction
    for fast in (False, True):
        pred, ok = lk_track_predicted(p1, p2, pts, CFG, velocity, fast=fast)[:2]
        d = np.linalg.norm(pred - plain, axis=1)[ok]
        assert np.median(d) < 0.01 and np.percentile(d, 95) < 0.05
    # A wildly wrong prediction falls back to plain LK instead of misleading it.
    pred, ok = lk_track_predicted(p1, p2, pts, CFG, -velocity * 3)[:2]
    assert np.median(np.linalg.norm(pred - plain, axis=1)[ok]) < 0.01


def test_blank_frames_lose_every_point():
    photo = cv2.cvtColor(trail_photo(), cv2.COLOR_BGR2GRAY)
    blank = np.full_like(photo, 128)
    pts = _features(photo, 30)
    # No texture to start from: LK's status fails (minimum eigenvalue test).
    assert not lk_track(Pyramid(blank, 3), Pyramid(photo, 3), pts, CFG)[1].any()
    # Into a blank frame LK may "converge" anywhere; the way back cannot start: inf error.
    res = lk_track_fb(Pyramid(photo, 3), Pyramid(blank, 3), pts, CFG)
    assert np.isinf(res.fb_error).all()


def test_forward_backward_error_flags_a_scene_cut():
    photo = cv2.cvtColor(trail_photo(), cv2.COLOR_BGR2GRAY)
    other = cv2.cvtColor(
        cv2.imread(str(shared("trail-stills", "forest_grass.png"))), cv2.COLOR_BGR2GRAY
    )
    other = cv2.resize(other, photo.shape[::-1])
    pts = _features(photo, 60)
    same = lk_track_fb(Pyramid(photo, 3), Pyramid(photo, 3), pts, CFG)
    cut = lk_track_fb(Pyramid(photo, 3), Pyramid(other, 3), pts, CFG)
    assert np.all(same.fb_error < 0.05)
    lost = ~cut.ok | (cut.fb_error > CFG.fb_threshold)
    assert lost.mean() > 0.8


def test_thesis_config_skips_the_check():
    cfg = TrackConfig.thesis()
    assert not cfg.fb_check and not cfg.predict
    photo = cv2.cvtColor(trail_photo(), cv2.COLOR_BGR2GRAY)
    res = lk_track_fb(Pyramid(photo, 3), Pyramid(photo, 3), _features(photo, 5), cfg)
    assert np.isnan(res.fb_error).all()


def test_level_one_patches_equal_a_reduced_frame():
    rng = np.random.default_rng(1)
    img = cv2.GaussianBlur((rng.random((720, 1280)) * 255).astype(np.uint8), (0, 0), 2)
    full = cv2.pyrDown(img)
    centres = np.array([[100, 100], [300, 200], [5, 5], [636, 355], [320, 359]])
    r = 16
    ours = Pyramid(img, 3).mosaic(1, centres, r).reshape(-1, 2 * r + 1, 2 * r + 1)
    for i, (cx, cy) in enumerate(centres):
        ys, xs = np.arange(cy - r, cy + r + 1), np.arange(cx - r, cx + r + 1)
        iy, ix = (ys >= 0) & (ys < full.shape[0]), (xs >= 0) & (xs < full.shape[1])
        expect = full[np.ix_(ys[iy], xs[ix])]
        assert np.abs(ours[i][np.ix_(iy, ix)].astype(int) - expect).max() <= 1


@pytest.mark.parametrize("bad", [dict(win_size=20), dict(max_level=-1), dict(fb_threshold=0)])
def test_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        replace(CFG, **bad)
