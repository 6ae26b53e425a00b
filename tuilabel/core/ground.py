"""Robust label motion from the ground around the points, not from each point's window alone.

Single-point LK breaks where a label point sits: a textureless trail surface, motion blur,
glare. But label points lie on the ground, and the ground moves as one surface: between two
frames it is (nearly) a homography. So many well-textured features are tracked on the ground,
a homography is fitted to them with RANSAC (the forward–backward check and RANSAC reject the
outliers among them), and each label point moves by it plus the median residual of the inlier
features near it (ground that is not quite flat). Where a point's own LK agrees with that
estimate within a pixel or two, its own (finer) answer is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .lk import Pyramid, TrackConfig, lk_track_fb

MIN_FEATURES = 40
MAX_FEATURES = 160
MIN_INLIERS = 12


@dataclass
class GroundState:
    """Features carried from frame to frame, with their last motion."""

    xy: np.ndarray  # (M, 2)
    velocity: np.ndarray | None = None


def detect_features(pyr: Pyramid, horizon: float, existing: np.ndarray | None = None) -> np.ndarray:
    """Shi–Tomasi corners below the horizon, found on the half-resolution level."""
    half = pyr[1]
    h, w = half.shape[:2]
    mask = np.zeros((h, w), np.uint8)
    mask[int(max(0, horizon / 2 + 4)) : h - 4, 4 : w - 4] = 255
    if existing is not None and len(existing):
        for x, y in (existing / 2).astype(int):
            cv2.circle(mask, (int(x), int(y)), max(4, w // 60), 0, -1)
    want = MAX_FEATURES - (0 if existing is None else len(existing))
    if want <= 0:
        return existing
    pts = cv2.goodFeaturesToTrack(half, want, 0.01, max(4, w // 60), mask=mask, blockSize=5)
    new = np.zeros((0, 2)) if pts is None else pts.reshape(-1, 2).astype(float) * 2 + 0.5
    return new if existing is None else np.concatenate([existing, new])


@dataclass(frozen=True)
class GroundStep:
    next_xy: np.ndarray  # label points
    ok: bool  # the ground motion was found
    inliers: int
    detail: str
    state: GroundState


def ground_step(
    prev: Pyramid,
    nxt: Pyramid,
    points_xy: np.ndarray,
    velocity_xy: np.ndarray | None,
    state: GroundState | None,
    config: TrackConfig,
    horizon: float,
) -> GroundStep:
    """Move ``points_xy`` from ``prev`` to ``nxt`` by the local ground motion."""
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    if state is None or len(state.xy) < MIN_FEATURES:
        feats = detect_features(prev, horizon, None if state is None else state.xy)
        fvel = None
        if state is not None and state.velocity is not None and len(state.velocity):
            mean_v = np.median(state.velocity, axis=0)
            fvel = np.concatenate(
                [state.velocity, np.tile(mean_v, (len(feats) - len(state.xy), 1))]
            )
    else:
        feats, fvel = state.xy, state.velocity
    n = len(pts)
    all_xy = np.concatenate([pts, feats])
    vel = None
    if velocity_xy is not None and fvel is not None:
        vel = np.concatenate([np.asarray(velocity_xy, float).reshape(-1, 2), fvel])
    res = lk_track_fb(prev, nxt, all_xy, config, vel)
    good = res.ok & (res.fb_error <= config.fb_threshold)
    f0, f1, fgood = feats, res.next_xy[n:], good[n:]
    kept = GroundState(f1[fgood], (f1 - f0)[fgood])
    if fgood.sum() < MIN_INLIERS:
        return GroundStep(
            pts, False, int(fgood.sum()), f"{int(fgood.sum())} ground features tracked", kept
        )
    hmat, inl = cv2.findHomography(f0[fgood], f1[fgood], cv2.RANSAC, 1.5)
    if hmat is None or inl is None or inl.sum() < MIN_INLIERS:
        k = 0 if inl is None else int(inl.sum())
        return GroundStep(pts, False, k, f"ground motion not found ({k} inliers)", kept)
    inl = inl.reshape(-1).astype(bool)
    src, dst = f0[fgood][inl], f1[fgood][inl]
    pred = cv2.perspectiveTransform(pts.reshape(-1, 1, 2), hmat).reshape(-1, 2)
    resid = dst - cv2.perspectiveTransform(src.reshape(-1, 1, 2), hmat).reshape(-1, 2)
    w = prev.size_wh[0]
    radius = 0.12 * w
    for i, p in enumerate(pts):
        d = np.linalg.norm(src - p, axis=1)
        near = d < radius
        if near.sum() >= 4:
            pred[i] += np.median(resid[near], axis=0)
    own, own_good = res.next_xy[:n], good[:n]
    agree = own_good & (np.linalg.norm(own - pred, axis=1) < 2.0)
    out = np.where(agree[:, None], own, pred)
    return GroundStep(out, True, int(inl.sum()), "", kept)
