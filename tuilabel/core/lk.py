"""Pyramidal Lucas–Kanade whose cost follows the points, not the frame.

OpenCV's Python API cannot take prebuilt pyramids (opencv/opencv#4777), so each call of
``cv2.calcOpticalFlowPyrLK`` on full frames rebuilds the pyramids of both frames — almost all
of its cost when a label has ten points. Here each frame's pyramid is built once, lazily
(:class:`Pyramid`), and on every level, coarse to fine, the solver runs with ``maxLevel=0`` on
a *mosaic*: the small patches around the points stacked into one image. That is the
pyramidal algorithm itself (the same positions, see the tests), at the cost of the patches.

Two further savings, both exact fallbacks to the plain algorithm when they do not apply:

* a constant-velocity prediction (:func:`lk_track_predicted`): starting from where a point
  was heading, the fine levels suffice; a doubtful result is tracked again from scratch;
* the forward–backward check (:func:`lk_track_fb`) reuses the forward pass's patches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class TrackConfig:
    """Tracking settings. ``TrackConfig.thesis()`` is the thesis's exact configuration."""

    win_size: int = 21
    max_level: int = 3
    max_iter: int = 30
    epsilon: float = 0.01
    #: OpenCV's minEigThreshold: below it a window has too little texture to track.
    min_eig: float = 1e-4
    #: Track each point back one frame and stop when it misses its start by more than this.
    fb_check: bool = True
    fb_threshold: float = 2.0
    #: Points closer than this in height (px) count as "the same height".
    min_separation: float = 1.0
    #: Start each point at a constant-velocity prediction, solving only ``predict_levels``
    #: pyramid levels above full resolution (the full pyramid again where doubtful).
    predict: bool = True
    predict_levels: int = 1
    #: When every point's last prediction was this close (px), try full resolution alone.
    fast_error: float = 2.0
    #: "points": each label point by its own LK window (the thesis's way, made robust);
    #: "ground": by the ground's motion around it (many features, RANSAC; see core.ground).
    method: str = "points"
    #: When the second point comes down to the first one's height: "stop" (the thesis:
    #: readjust the points) or "drop" the first point and go on.
    bottom_rule: str = "stop"
    #: A path whose first point starts on the bottom row keeps it there, slid along the line
    #: through its first two points every frame (forwards and backwards alike): that point
    #: is the line's end at the image edge, not a spot on the ground.
    anchor_bottom: bool = False
    #: The longer side (px) of the image the trackers work on. A frame more than 1.41
    #: (sqrt 2) times as big is tracked on the level of its pyramid nearest this size in
    #: ratio (3840x2160 on 960x540, 1920x1080 on 960x540, 2560x1440 on 1280x720), so that
    #: the windows, the ground features and the thresholds in pixels keep the scale of the
    #: scene they were set at (on 848x480 and 1280x720 walks), and a 4K frame costs little
    #: more than a 720p one; labels stay in source pixels. 0: always full resolution.
    work_size: int = 1280

    def work_level(self, size_wh: tuple[int, int]) -> int:
        """The pyramid level a ``size_wh`` frame is tracked on (see ``work_size``): the one
        whose longer side is nearest ``work_size`` in ratio, 0 for anything smaller."""
        if self.work_size == 0:
            return 0
        ratio = max(size_wh) / self.work_size
        return max(0, round(math.log2(ratio))) if ratio > 0 else 0

    @classmethod
    def thesis(cls) -> TrackConfig:
        """The thesis's tracker: plain pyramidal LK, its status as the only loss rule, on
        the full-resolution frame whatever its size."""
        return cls(fb_check=False, predict=False, work_size=0)

    @classmethod
    def named(cls, name: str) -> TrackConfig:
        """The tracker a user names (``--tracker``): ``robust`` (the labeler's default),
        ``points`` (each point by its own LK window) or ``thesis``."""
        return {"robust": cls.robust, "points": cls, "thesis": cls.thesis}[name]()

    @classmethod
    def robust(cls) -> TrackConfig:
        """Points moved by the local ground motion; the first point dropped at the bottom."""
        return cls(method="ground", bottom_rule="drop", anchor_bottom=True)

    def __post_init__(self) -> None:
        if not 3 <= self.win_size <= 201 or self.win_size % 2 == 0:
            raise ValueError(f"win_size must be an odd number in 3..201, got {self.win_size}")
        if not 0 <= self.max_level <= 8:
            raise ValueError(f"max_level must be 0..8, got {self.max_level}")
        if not (0 < self.fb_threshold <= 1e4):  # NaN fails too: it would turn the check off
            raise ValueError(
                f"fb_threshold must be a number in (0, 10000] px, got {self.fb_threshold}"
            )
        if self.method not in ("points", "ground"):
            raise ValueError(f"method must be 'points' or 'ground', got {self.method!r}")
        if self.work_size != 0 and not 32 <= self.work_size <= 100_000:
            raise ValueError(f"work_size must be 0 or 32..100000 px, got {self.work_size}")
        if self.bottom_rule not in ("stop", "drop"):
            raise ValueError(f"bottom_rule must be 'stop' or 'drop', got {self.bottom_rule!r}")


class Pyramid:
    """A Gaussian pyramid [full, 1/2, 1/4, ...] of one grayscale frame, built lazily.

    Levels are made by ``cv2.pyrDown``, as OpenCV's LK builds them, when first asked for.
    :meth:`mosaic` on level 1 does not build level 1 at all: it reduces only the
    full-resolution patches around the points.
    """

    def __init__(self, gray: np.ndarray, max_level: int) -> None:
        self._levels = [np.ascontiguousarray(gray)]
        h, w = gray.shape[:2]
        n = 0
        while n < max_level and min(h, w) >= 32:
            h, w = (h + 1) // 2, (w + 1) // 2
            n += 1
        self.max_level = n

    def __len__(self) -> int:
        return self.max_level + 1

    def __getitem__(self, level: int) -> np.ndarray:
        while len(self._levels) <= level:
            self._levels.append(cv2.pyrDown(self._levels[-1]))
        return self._levels[level]

    @property
    def size_wh(self) -> tuple[int, int]:
        h, w = self._levels[0].shape[:2]
        return w, h

    def coarser(self, by: int = 1) -> Pyramid:
        """This pyramid from level ``by`` up, as a pyramid of its own (its level 0 is this
        one's level ``by``, made even where this one stops short of it; coordinates there
        are these divided by ``2**by``). It shares the levels, all built now."""
        self[max(self.max_level, by)]
        view = Pyramid.__new__(Pyramid)
        view._levels = self._levels[by:]
        view.max_level = max(0, self.max_level - by)
        return view

    def mosaic(self, level: int, centres: np.ndarray, r: int) -> np.ndarray:
        """The (2r+1)-square patches of ``level`` around integer ``centres`` (N, 2), stacked
        top to bottom into one (N*(2r+1), 2r+1) image.

        Outside the image, pixels repeat its edge; on level 1 made from full-resolution
        patches they continue the reduction of the mirrored image instead (both are made up
        pixels, seen only by a window that reaches out of the frame).
        """
        if level != 1 or len(self._levels) > 1:
            return _gather(self[level], centres - r, 2 * r + 1, cv2.BORDER_REPLICATE)
        # Level-1 pixel i is reduced from full-resolution pixels 2i-2 .. 2i+2, so the level-1
        # patch [c-r-2, c+r+2] comes from an even-aligned full-resolution patch of 2(2r+5)
        # pixels. Reduce all of them in one call, then drop the 2-pixel seams.
        s1 = 2 * r + 1
        big = s1 + 4
        full = _gather(self._levels[0], 2 * (centres - r - 2), 2 * big, cv2.BORDER_REFLECT_101)
        down = cv2.pyrDown(full).reshape(-1, big, big)
        return np.ascontiguousarray(down[:, 2:-2, 2:-2]).reshape(-1, s1)


def _gather(img: np.ndarray, origins: np.ndarray, size: int, border: int) -> np.ndarray:
    """``size``-square patches of ``img`` at top-left corners ``origins`` (N, 2), stacked
    top to bottom; ``border`` makes up the pixels outside the image."""
    h, w = img.shape[:2]
    tiles = []
    for x0, y0 in origins.tolist():
        x1, y1 = x0 + size, y0 + size
        if x0 >= 0 and y0 >= 0 and x1 <= w and y1 <= h:
            tiles.append(img[y0:y1, x0:x1])
            continue
        cx0, cy0, cx1, cy1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        if cx0 >= cx1 or cy0 >= cy1:  # wholly outside: nothing to see
            tiles.append(np.zeros((size, size), dtype=img.dtype))
            continue
        pads = (cy0 - y0, y1 - cy1, cx0 - x0, x1 - cx1)
        mode = border
        if mode == cv2.BORDER_REFLECT_101 and (
            max(pads[0], pads[1]) >= cy1 - cy0 or max(pads[2], pads[3]) >= cx1 - cx0
        ):
            mode = cv2.BORDER_REPLICATE  # too little inside to mirror
        tiles.append(cv2.copyMakeBorder(img[cy0:cy1, cx0:cx1], *pads, mode))
    return np.concatenate(tiles, axis=0)


@dataclass
class Patches:
    """The patch centres and mosaics one LK pass used on each level (key = level); centres
    None where the pass solved on the whole level image (its "mosaic")."""

    centres: dict[int, np.ndarray | None]
    mosaics: dict[int, np.ndarray]

    def take(self, idx: np.ndarray) -> Patches:
        """The patches of points ``idx`` only, in that order."""
        out = Patches({}, {})
        for level, c in self.centres.items():
            m = self.mosaics[level]
            if c is None:  # the whole level, not patches (see lk_track)
                out.centres[level], out.mosaics[level] = None, m
                continue
            s = m.shape[1]
            out.centres[level] = c[idx]
            out.mosaics[level] = m.reshape(-1, s, s)[idx].reshape(-1, s)
        return out


#: Solve on the whole pyramid level instead of a mosaic when the points' patches would add up
#: to more than this share of the level's pixels (cutting and stacking them then costs more
#: than it saves).
DIRECT_SHARE = 0.15


def _radius(config: TrackConfig) -> int:
    """Patch radius: the window plus 6 pixels a point may move within one level's solve."""
    return config.win_size // 2 + 6


def lk_track(
    pyr_prev: Pyramid,
    pyr_next: Pyramid,
    points_xy: np.ndarray,
    config: TrackConfig,
    guess_xy: np.ndarray | None = None,
    levels: int | None = None,
    reuse: tuple[Patches | None, Patches | None] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[Patches, Patches]]:
    """Pyramidal LK of ``points_xy`` (N, 2) from one frame's pyramid to the next one's.

    ``guess_xy``: initial estimate of the new positions (OpenCV's OPTFLOW_USE_INITIAL_FLOW).
    ``levels``: how many levels above full resolution to use (default ``config.max_level``).
    ``reuse``: (prev, next) patches cut earlier from these same frames (either may be None)
    to solve on instead of cutting new ones; a point too far from a reused patch's centre
    is flagged stale.

    Returns (next_xy, ok, stale, (prev_patches, next_patches)). ``ok`` is False where LK
    failed at full resolution (too little texture, or the point left the image), as
    OpenCV's status; ``stale`` marks points the reused patches could not serve (their
    result is meaningless: solve them again without ``reuse``).
    """
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    empty = Patches({}, {})
    if n == 0:
        return pts.copy(), np.zeros(0, bool), np.zeros(0, bool), (empty, empty)
    top = min(len(pyr_prev), len(pyr_next)) - 1
    top = min(top, config.max_level if levels is None else levels)
    win = int(config.win_size)
    r = _radius(config)
    size = 2 * r + 1
    reach = r - win // 2 - 1  # farthest a point may sit from its patch centre
    offsets = np.zeros((n, 2))
    offsets[:, 1] = np.arange(n) * size  # patch i sits in rows i*size ... of a mosaic
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, config.max_iter, config.epsilon)
    disp = np.zeros_like(pts) if guess_xy is None else np.asarray(guess_xy, float) - pts
    disp = disp / (1 << top)
    ok = np.ones(n, bool)
    stale = np.zeros(n, bool)
    used_prev, used_next = Patches({}, {}), Patches({}, {})
    w0, h0 = pyr_next.size_wh
    old_p, old_q = reuse if reuse is not None else (None, None)
    for level in range(top, -1, -1):
        p = pts / (1 << level)
        q = p + disp
        direct = n * size * size > DIRECT_SHARE * (w0 >> level) * (h0 >> level)
        if direct:
            # So many points that their patches would cover much of the level: solve on the
            # level itself (OpenCV's own per-level step), no patches cut.
            pc = qc = None
            prev_m, next_m = pyr_prev[level], pyr_next[level]
            base_p = base_q = np.zeros((n, 2))
        else:
            pc, prev_m = _patches(pyr_prev, old_p, level, p, r, reach, stale)
            qc, next_m = _patches(pyr_next, old_q, level, q, r, reach, stale)
            base_p = offsets + r - pc
            base_q = offsets + r - qc
        used_prev.centres[level], used_prev.mosaics[level] = pc, prev_m
        used_next.centres[level], used_next.mosaics[level] = qc, next_m
        res, status, _ = cv2.calcOpticalFlowPyrLK(
            prev_m,
            next_m,
            (p + base_p).astype(np.float32).reshape(-1, 1, 2),
            (q + base_q).astype(np.float32).reshape(-1, 1, 2),
            winSize=(win, win),
            maxLevel=0,
            criteria=criteria,
            flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
            minEigThreshold=config.min_eig,
        )
        new_q = res.reshape(-1, 2) - base_q
        good = status.reshape(-1).astype(bool)
        if not direct:
            # A result that left its patch matched a neighbour's pixels: not a measurement.
            good &= (np.abs(new_q - qc) <= reach).all(axis=1)
        # As in OpenCV, a failure on a coarse level keeps the guess; only full resolution
        # decides the status.
        q = np.where(good[:, None], new_q, q)
        disp = q - p
        if level == 0:
            ok = good
        else:
            disp *= 2.0
    next_xy = pts + disp
    inside = (
        (next_xy[:, 0] >= 0)
        & (next_xy[:, 0] <= w0 - 1)
        & (next_xy[:, 1] >= 0)
        & (next_xy[:, 1] <= h0 - 1)
    )
    return next_xy, ok & inside, stale, (used_prev, used_next)


def _patches(
    pyr: Pyramid,
    old: Patches | None,
    level: int,
    at: np.ndarray,
    r: int,
    reach: int,
    stale: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The patch centres and mosaic of ``level`` for points ``at``: those of ``old`` where it
    has them (marking in ``stale``, in place, points too far from their patch), else cut."""
    if old is not None and old.centres.get(level) is not None:
        centres = old.centres[level]
        stale |= (np.abs(at - centres) > reach).any(axis=1)
        return centres, old.mosaics[level]
    centres = np.rint(at).astype(np.int64)
    return centres, pyr.mosaic(level, centres, r)


@dataclass
class LKResult:
    """One frame-to-frame step of :func:`lk_track_fb`."""

    next_xy: np.ndarray  # (N, 2) new positions
    ok: np.ndarray  # (N,) LK status at full resolution
    fb_error: np.ndarray  # (N,) forward-backward distance (inf: way back failed; NaN: no check)
    pred_error: np.ndarray | None  # (N,) distance from the prediction, None unpredicted
    next_patches: Patches  # the next frame's patches around the points (for the next step)


def _doubt_radius(config: TrackConfig, levels: int) -> float:
    """How far from its prediction a point solved on ``levels`` levels may end up."""
    if levels == 0:
        return 2.0 * config.fast_error
    return 0.5 * (config.win_size // 2) * (1 << levels)


def lk_track_predicted(
    pyr_prev: Pyramid,
    pyr_next: Pyramid,
    points_xy: np.ndarray,
    config: TrackConfig,
    velocity_xy: np.ndarray | None,
    prev_patches: Patches | None = None,
    fast: bool = False,
) -> tuple[np.ndarray, np.ndarray, tuple[Patches, Patches], int | None]:
    """LK that starts from a constant-velocity prediction and needs few pyramid levels.

    Camera motion changes little between two frames (a walker's bob accelerates ~1 px per
    frame squared at 720p), so starting each point at ``points + velocity`` leaves a small
    residual: ``config.predict_levels`` levels resolve it, and full resolution alone does
    when the last prediction was good (``fast``). A point whose result is doubtful (LK
    failed, or it ended farther from the prediction than those levels can reach) climbs to
    more levels and at last to plain pyramidal LK from scratch, so the answer is plain LK's
    whenever the prediction misled. ``prev_patches``: the previous frame's patches already
    cut around these points.

    Returns (next_xy, ok, patches of the first solve, its levels or None for the full
    pyramid).
    """
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    usable = velocity_xy is not None and config.predict
    ladder: list[int | None] = []
    if usable:
        ladder = ([0] if fast else []) + [
            lv for lv in (config.predict_levels,) if lv < config.max_level
        ]
    ladder.append(None)  # plain pyramidal LK, no prediction
    guess = pts + np.asarray(velocity_xy, float).reshape(-1, 2) if usable else None
    nxt = np.empty_like(pts)
    ok = np.zeros(len(pts), bool)
    todo = np.arange(len(pts))
    first_patches: tuple[Patches, Patches] | None = None
    first_levels: int | None = None
    for step, levels in enumerate(ladder):
        g = None if levels is None else guess[todo]
        reuse = (prev_patches if step == 0 else None, None)
        res, res_ok, stale, patches = lk_track(
            pyr_prev, pyr_next, pts[todo], config, g, levels, reuse=reuse
        )
        if step == 0:
            first_patches, first_levels = patches, levels
        nxt[todo], ok[todo] = res, res_ok
        if levels is None:
            # Plain LK is the last word, but a reused patch that did not fit is no answer.
            if stale.any():
                again, ok_again, _, _ = lk_track(pyr_prev, pyr_next, pts[todo[stale]], config)
                nxt[todo[stale]], ok[todo[stale]] = again, ok_again
            break
        doubt = stale | ~res_ok | (np.linalg.norm(res - g, axis=1) > _doubt_radius(config, levels))
        todo = todo[doubt]
        if len(todo) == 0:
            break
    assert first_patches is not None
    return nxt, ok, first_patches, first_levels


def lk_track_fb(
    pyr_prev: Pyramid,
    pyr_next: Pyramid,
    points_xy: np.ndarray,
    config: TrackConfig,
    velocity_xy: np.ndarray | None = None,
    prev_patches: Patches | None = None,
    fast: bool = False,
) -> LKResult:
    """LK forwards and, when ``config.fb_check``, back again.

    ``fb_error`` is the distance between each point and where its tracked position tracks
    back to. The way back starts from the reversed prediction of the previous step, never
    from this step's answer, so the check stays independent of the forward result.
    ``next_patches`` are the next frame's patches, cut where the points were expected:
    pass them (reordered with :meth:`Patches.take`) as ``prev_patches`` of the following
    step. ``fast``: the previous step's predictions were all within ``config.fast_error``.
    """
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    nxt, ok, (fwd_prev, fwd_next), levels = lk_track_predicted(
        pyr_prev, pyr_next, pts, config, velocity_xy, prev_patches, fast
    )
    predicted = velocity_xy is not None and config.predict
    pred_err = np.linalg.norm(nxt - pts - velocity_xy, axis=1) if predicted else None
    if not config.fb_check:
        return LKResult(nxt, ok, np.full(len(nxt), np.nan), pred_err, fwd_next)
    back_v = -np.asarray(velocity_xy, float).reshape(-1, 2) if predicted else None
    if back_v is not None and levels is not None:
        # The way back crosses the same two frames: solve it on the forward pass's patches,
        # at full resolution from the reversed prediction (its error is the forward one's;
        # a point it does not bring home within reach climbs the ladder like any other).
        guess = nxt + back_v
        back, ok_back, stale, _ = lk_track(
            pyr_next, pyr_prev, nxt, config, guess, 0, reuse=(fwd_next, fwd_prev)
        )
        redo = stale | ~ok_back | (np.linalg.norm(back - guess, axis=1) > _doubt_radius(config, 0))
        # A point that fails the check on that one-level solve gets the whole ladder before
        # it is called lost: started as far from home as the forward guess missed, one
        # level can stop partway on a point tracked right (a jolting camera). A point
        # really lost (occluded, a cut) fails again; the rest pay nothing.
        redo |= np.linalg.norm(back - pts, axis=1) > config.fb_threshold
        if redo.any():
            again, ok_again, _, _ = lk_track_predicted(
                pyr_next, pyr_prev, nxt[redo], config, back_v[redo]
            )
            back[redo], ok_back[redo] = again, ok_again
    else:
        back, ok_back, _, _ = lk_track_predicted(pyr_next, pyr_prev, nxt, config, back_v)
    fb = np.linalg.norm(back - pts, axis=1)
    return LKResult(nxt, ok, np.where(ok_back, fb, np.inf), pred_err, fwd_next)
