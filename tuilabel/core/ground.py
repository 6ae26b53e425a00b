"""Robust label motion from the ground around the points, not from each point's window alone.

Single-point LK breaks where a label point sits: a textureless trail surface, motion blur,
glare. But label points lie on the ground, and the ground moves as one surface: between two
frames it is (nearly) a homography. So many well-textured features are tracked on the ground
(from the highest label point down: not the distance beyond the path's end), on the
half-resolution pyramid, a homography is fitted to them with RANSAC (which rejects the
outliers among them: the features go forwards only, the label points keep the
forward–backward check), and each label point moves by it plus a local fit of the residuals
of its nearest inlier features (ground that is not quite flat, and a wide-angle lens that
bends its motion away from any one homography). Each point's own LK then starts from that
estimate: where its window has texture, it holds both ways and stays within a pixel or two
of it, its own (finer) answer is kept. A point on smooth paving has no texture of its own:
it moves by the homography plus the departures from it of two *row probes*, the nearest
textured spots either side of it on its row (the path's edges, usually), interpolated
across the row (see :func:`row_probes`)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from .lk import Pyramid, TrackConfig, lk_track, lk_track_fb

MIN_FEATURES = 40
MAX_FEATURES = 160
MIN_INLIERS = 12
CHECK_EVERY = 4  # one ground feature in this many is tracked back, as a check of the frame
MIN_HOME = 0.15  # fewer of those coming home: the ground is lost
NEIGHBOURS = 30  # inlier features whose residuals make a label point's local correction
ABOVE_POINTS = 40  # px over the highest label point that ground features may be found at
#: OpenCV's minEigThreshold for the label points' own LK and their probes': the default
#: (1e-4) passes a window on smooth paving with one slab joint in it, where LK slides along
#: the joint.
OWN_MIN_EIG = 3e-3
#: LK window of the ground features on the half-resolution level (30 px of the frame): they
#: are corners, picked for their texture, and the label points' 21 cost a third of the
#: robust tracker's time. On the real walks the effort figures held (bench/effort.py --real);
#: on the synthetic troubles (blur) they moved within their seed-to-seed spread, a little up.
FEATURE_WIN = 15
PROBE_TEXTURE = 0.1  # of the row's 90th-percentile min-eigenvalue: a probe's spot is textured
PROBE_GAP = 6.0  # px: the nearest a probe sits to its point


@dataclass
class GroundState:
    """Features carried from frame to frame, with their last motion."""

    xy: np.ndarray  # (M, 2)
    velocity: np.ndarray | None = None


def detect_features(
    pyr: Pyramid,
    horizon: float,
    existing: np.ndarray | None = None,
    points: np.ndarray | None = None,
) -> np.ndarray:
    """Shi–Tomasi corners on the ground the label points lie on, found on the half-resolution
    level: below the horizon and, given the label ``points``, no higher than
    :data:`ABOVE_POINTS` px over the highest of them. What lies beyond the path's far end
    (buildings, parked cars, tree crowns, the far hillside) is not the ground that carries
    the points, yet it is where the corners are strongest: fitted with them, the one motion
    follows the distance and the points on the ground near the camera drift."""
    half = pyr[1]
    h, w = half.shape[:2]
    top = horizon
    if points is not None and len(points):
        top = max(top, float(np.min(points[:, 1])) - ABOVE_POINTS)
    mask = np.zeros((h, w), np.uint8)
    mask[int(max(0, top / 2 + 4)) : h - 4, 4 : w - 4] = 255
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
        feats = detect_features(prev, horizon, None if state is None else state.xy, pts)
        fvel = None
        if state is not None and state.velocity is not None and len(state.velocity):
            mean_v = np.median(state.velocity, axis=0)
            fvel = np.concatenate(
                [state.velocity, np.tile(mean_v, (len(feats) - len(state.xy), 1))]
            )
    else:
        feats, fvel = state.xy, state.velocity
    # The features' last motion predicts their next one, except on a run's first step (no
    # velocity for the label points: the features' is stale too).
    fvel_ = fvel if velocity_xy is not None else None
    # The ground features go forwards, on the half-resolution pyramid (the motion model
    # needs them by the hundred, not to a tenth of a pixel): RANSAC sorts out their
    # outliers. Only every CHECK_EVERY-th comes back, as a sample: when too few of them come
    # home (a blank, glared or blurred next frame, where LK still "moves" every feature by
    # its prediction) the ground is lost.
    half_prev, half_next = prev.coarser(), nxt.coarser()
    one_way = replace(
        config,
        fb_check=False,
        max_level=max(0, config.max_level - 1),
        fb_threshold=config.fb_threshold / 2,
        win_size=min(config.win_size, FEATURE_WIN),
    )
    h0, hv = feats / 2, None if fvel_ is None else fvel_ / 2
    fres = lk_track_fb(half_prev, half_next, h0, one_way, hv)
    f0, f1, fgood = feats, fres.next_xy * 2, fres.ok.copy()
    sample = np.arange(0, len(feats), CHECK_EVERY)
    if len(sample):
        back_v = None if hv is None else -hv[sample]
        back = lk_track_fb(half_next, half_prev, fres.next_xy[sample], one_way, back_v)
        home = back.ok & (np.linalg.norm(back.next_xy - h0[sample], axis=1) <= one_way.fb_threshold)
        fgood[sample] &= home
        if home.mean() < MIN_HOME:
            kept = GroundState(f1[fgood], (f1 - f0)[fgood])
            detail = f"{int(home.sum())} of {len(sample)} ground features tracked back"
            return GroundStep(pts, False, 0, detail, kept)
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
    resid = dst - cv2.perspectiveTransform(src.reshape(-1, 1, 2), hmat).reshape(-1, 2)
    n = len(pts)
    probes, owner = row_probes(half_prev[0], pts, config.win_size)
    both = np.concatenate([pts, probes])
    by_h = cv2.perspectiveTransform(both.reshape(-1, 1, 2), hmat).reshape(-1, 2)
    pred = by_h[:n] + local_offsets(pts, src, resid)
    # Each point's own LK, and its probes', from the ground's prediction: held only where
    # the window has texture (a slab joint or a stain on smooth paving lets LK slide along
    # it) and the answer stays within a pixel or two of the prediction.
    start = np.concatenate([pred, by_h[n:]])
    own, own_good = own_refined(prev, nxt, both, start, replace(config, min_eig=OWN_MIN_EIG))
    off = own - start
    held = own_good & (np.linalg.norm(off, axis=1) < 2.0)
    out = np.where(held[:n, None], own[:n], pred)
    # A point on featureless ground between two probes that held moves by the homography
    # plus their departures from it, interpolated across the row (see row_probes).
    k = len(owner)
    if k:
        left, right = np.arange(n, n + k), np.arange(n + k, n + 2 * k)
        use = held[left] & held[right] & ~held[owner]
        t = ((pts[owner, 0] - both[left, 0]) / (both[right, 0] - both[left, 0]))[:, None]
        lateral = by_h[owner] + (1 - t) * off[left] + t * off[right]
        out[owner[use]] = lateral[use]
    return GroundStep(out, True, int(inl.sum()), "", kept)


def row_probes(half: np.ndarray, points: np.ndarray, win: int) -> tuple[np.ndarray, np.ndarray]:
    """For each label point, the nearest textured spot on either side of it along its row
    (on the half-resolution frame ``half``): (probes, owner), the left probes then the right
    ones, ``owner[i]`` the point whose probes are ``probes[i]`` and ``probes[k + i]``.

    On smooth paving a label point's own window sees nothing to track, and the ground
    features around it are few and far, most on plants and verges that stand off the
    ground: the model's motion there drifts sideways, a fraction of a pixel a frame, always
    the same way. The path's edges and the texture just past them are on the ground at the
    point's own row; their departures from the model, interpolated across the row, move the
    point as the edges move. Textured: a min-eigenvalue above :data:`PROBE_TEXTURE` of the
    row's 90th percentile; a point without a probe on both sides gets none."""
    h, w = half.shape[:2]
    n = len(points)
    if n == 0:
        return np.zeros((0, 2)), np.zeros(0, int)
    m = win // 4 + 1  # the probe's window stays inside the frame
    rows = np.rint(np.clip(points[:, 1] / 2, max(m, 3), h - 1 - max(m, 3))).astype(int)
    # The min-eigenvalue (5x5 block, 3x3 Sobel) of a row needs 3 rows either side: one call
    # on those 7-row strips stacked, its every 7th row, is the rows' own (and a third of
    # the cost of the band they span).
    strips = half[(rows[:, None] + np.arange(-3, 4)[None]).reshape(-1)]
    eig = cv2.cornerMinEigenVal(strips, 5)[3::7]  # (n, w)
    xs = np.arange(w)
    q = int(0.9 * (w - 1))
    level = np.partition(eig, q, axis=1)[:, q : q + 1]  # the row's 90th percentile
    textured = (eig > PROBE_TEXTURE * level) & ((xs >= m) & (xs <= w - 1 - m))[None]
    x = points[:, 0:1] / 2
    on_left = textured & (xs[None] < x - PROBE_GAP / 2)
    on_right = textured & (xs[None] > x + PROBE_GAP / 2)
    owner = np.nonzero(on_left.any(axis=1) & on_right.any(axis=1))[0]
    lx = w - 1 - np.argmax(on_left[owner, ::-1], axis=1)
    rx = np.argmax(on_right[owner], axis=1)
    y = 2 * rows[owner] + 0.5
    probes = np.column_stack([2 * np.concatenate([lx, rx]) + 0.5, np.concatenate([y, y])])
    return probes.astype(float), owner


def own_refined(
    prev: Pyramid, nxt: Pyramid, pts: np.ndarray, pred: np.ndarray, config: TrackConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Each point's own LK, started at the ground's prediction ``pred`` and solved on the two
    finest levels (all it may move and still agree with the ground), then tracked back from
    there by the reversed ground motion: (positions, True where LK held both ways and came
    home within ``config.fb_threshold``)."""
    lv = min(1, config.max_level)
    own, ok, _, _ = lk_track(prev, nxt, pts, config, pred, lv)
    back, ok_back, _, _ = lk_track(nxt, prev, own, config, own - (pred - pts), lv)
    home = np.linalg.norm(back - pts, axis=1) <= config.fb_threshold
    return own, ok & ok_back & home


def local_offsets(points: np.ndarray, src: np.ndarray, resid: np.ndarray) -> np.ndarray:
    """The ground's departure from the homography at each label point: an affine fit (in
    position) of the residuals of its :data:`NEIGHBOURS` nearest inlier features, weighted
    down with distance, read at the point. A wide-angle lens bends the ground's motion away
    from any one homography most at the bottom and the sides; a local fit follows the bend
    where a median of the residuals nearby lags it. Slopes are held small (ridge) so that
    neighbours all on one side, or on one line, cannot tilt the fit far."""
    n, m = len(points), len(src)
    out = np.zeros((n, 2))
    if m < 6:
        return out
    k = min(NEIGHBOURS, m)
    d = np.linalg.norm(points[:, None, :] - src[None, :, :], axis=2)  # (n, m)
    idx = np.argpartition(d, k - 1, axis=1)[:, :k]
    dk = np.take_along_axis(d, idx, axis=1)
    scale = np.median(dk, axis=1, keepdims=True) + 1.0
    w = 1.0 / (1.0 + (dk / scale) ** 2)  # (n, k)
    rel = (src[idx] - points[:, None, :]) / scale[..., None]  # (n, k, 2), unitless
    a = np.concatenate([rel, np.ones((n, k, 1))], axis=2)  # (n, k, 3)
    aw = a * w[..., None]
    normal = np.einsum("nki,nkj->nij", aw, a) + np.diag([RIDGE, RIDGE, 0.0])[None]
    rhs = np.einsum("nki,nkc->nic", aw, resid[idx])  # (n, 3, 2)
    coef = np.linalg.solve(normal, rhs)
    return coef[:, 2, :]


RIDGE = 1.0  # against steep local slopes (in units of the neighbours' spread)
