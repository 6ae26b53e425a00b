"""Truth for the real walks that does not come from tuilabel's tracking.

    python bench/walk_truth.py [--walks ../shared/data/walks] [--out bench/truth] [--sheet DIR]
                               [--edges run|boundary]

For each clip in ``--walks`` (``path-walk-a.mp4``, ``path-walk-b.mp4``) every frame is
segmented on its own terms: the paved path is the region of the frame whose colour and
smoothness match the pavement, connected to the bottom row. No point is carried from frame
to frame by optical flow; the only thing one frame hands to the next is the colour model and
where the path met the bottom row, so that a frame's segmentation starts where the path was.

Per frame:

1. Features per pixel (a 2x smaller image, blurred): CIE Lab colour and the local standard
   deviation of lightness (pavement is smooth; shrubs, gravel and bark are not).
2. A Gaussian model of the pavement's features (mean, covariance), fitted to the previous
   frame's path pixels in the lower half (on frame 0 to a seed box at the bottom centre);
   pixels within a Mahalanobis distance of the model are pavement.
3. Cleaned (closing bridges the joints between slabs, opening drops specks), then scanned
   up from the bottom row: in each row the run of pavement that continues the run below
   (overlapping it, not suddenly wider: a wider run is the path merging with a car park or
   a kerb, and ends the scan). The run's middle is the centre line; the last row reached is
   how far up the path is visible.

Outputs in ``--out``, per walk:

* ``<walk>.centre.csv``: ``frame,y,x,left,right`` every 8th row from the bottom to the
  visible top: the centre line and the path's edges (source pixels);
* ``<walk>.truth.csv``: a tuilabel label file, one manual path per frame: ten points at equal
  arc length along the smoothed centre line, the first on the bottom row, the last at the
  visible top (what ``tuilabel agree``/``bench/effort.py --real`` compare against);
* with ``--sheet DIR``: contact sheets (every 15th frame) with the edges and line drawn, to
  check the truth by eye.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tuilabel.core.frames import open_frames  # noqa: E402
from tuilabel.core.geometry import point_at_fraction  # noqa: E402
from tuilabel.core.labels import FrameLabel, Labels, PathLabel, write_labels  # noqa: E402

#: The walks, and which way in time each is segmented: from an end where the frame's bottom
#: shows plain path. path-walk-b begins where a pad by a doorway joins the path at the
#: bottom of the frame; from its end, the path's bottom run comes in known and the pad that
#: slides in is held off (BOTTOM_SLACK). path-walk-a ends over a gravel bed by a low
#: concrete wall, its beginning is plain path.
#: ``floor``: variances added under the model's lightness, a*, b* and texture. Lightness
#: gets a wide one so that a shadow on the path (darker, barely another colour) stays
#: pavement; path-walk-b's sun is harsh (pavement at L 239, in a tree's shadow at L 27-63,
#: b* 15 lower under the blue sky), so there lightness is all but ignored and b* widened:
#: colour and smoothness still tell pavement from gravel (b* +11) and grass (b* +17).
WALKS = {
    "path-walk-a": dict(backwards=False, floor=(1500.0, 1.0, 1.0, 1.0)),
    "path-walk-b": dict(backwards=True, floor=(2e4, 1.0, 16.0, 1.0)),
}
#: Frames whose segmentation fails the check by eye (contact sheet every 6th frame): no
#: truth is written for them, rather than a wrong one.
EXCLUDED = {
    # tall grass leaning over the left edge in a low sun: the edge bulges out at the top
    "path-walk-a": [(244, 266)],
    # 0-43: a concrete pad by a doorway joins the path at the bottom (no edge to find; in
    # 43 its last corner still pulls the right edge in by 36 px at the bottom row);
    # 223-231: the right edge hooks in over the bottom rows (8-29 px at the bottom row) where
    # the paving's edge runs on straight to the frame's corner: its sunlit corner is left out;
    # 240-351: a gravel bed as pale as the pavement joins its right edge, then a tree's
    # dappled shadow covers its left half (its edge is pulled in)
    "path-walk-b": [(0, 43), (223, 231), (240, 351)],
}
SCALE = 2  # segment at half size
ROW_STEP = 8  # rows between centre samples in the .centre.csv (source pixels)
MAX_D2 = 16.0  # squared Mahalanobis distance that still counts as pavement
MIN_ROWS = 40  # rows (half size): a shorter path is not a finding
MIN_RUN = 3  # px (half size): a narrower run ends the scan
MAX_GAP = 4  # rows (half size) without the path that a scan steps over
BOTTOM_GROW = 1.01  # how much wider the bottom row's run may grow from frame to frame
MODEL_RATE = 0.2  # how far each frame moves the pavement model
BOTTOM_SLACK = 6  # px (half size) the path's bottom run may move from frame to frame
MAX_MERGE = 20  # rows (half size) of a run cut back at a merge before the scan ends
#: ``--edges boundary``: how far (source px) outside and inside a run's end the pavement's
#: boundary is looked for, and how much stronger than the pavement's own texture its
#: gradient must be (else the run's end stands).
BOUNDARY_OUT, BOUNDARY_IN, BOUNDARY_STRONG = 24, 4, 6.0


@dataclass
class FrameTruth:
    rows: np.ndarray  # (N,) source-pixel rows, bottom first
    centre: np.ndarray  # (N,)
    left: np.ndarray
    right: np.ndarray
    #: The edges before the fit (source pixels, bottom first): as the scan found them, or
    #: moved to the paving's boundary (``segment_walk(boundary=True)``).
    raw_left: np.ndarray | None = None
    raw_right: np.ndarray | None = None

    @property
    def top(self) -> float:
        return float(self.rows[-1])

    def bottom_extrapolation(self, rows: int = 4) -> float:
        """How far (source px) the fitted edges stand off the scanned ones over the bottom
        ``rows`` rows (half size) of the frame: large where an edge is hidden there (leaves,
        a shadow) or bends away, and the fit's end is all the truth has."""
        if self.raw_left is None or self.raw_right is None:
            return 0.0
        k = min(rows, len(self.rows))
        return float(
            max(
                np.abs(self.left[:k] - self.raw_left[:k]).max(),
                np.abs(self.right[:k] - self.raw_right[:k]).max(),
            )
        )


def features(bgr: np.ndarray) -> np.ndarray:
    small = cv2.resize(bgr, None, fx=1 / SCALE, fy=1 / SCALE, interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (3, 3), 0)
    lab = cv2.cvtColor(small, cv2.COLOR_BGR2LAB).astype(np.float32)
    L = lab[..., 0]
    mean = cv2.blur(L, (7, 7))
    sq = cv2.blur(L * L, (7, 7))
    std = np.sqrt(np.maximum(sq - mean * mean, 0))
    return np.dstack([lab, std[..., None]])


def fit(
    feat: np.ndarray, mask: np.ndarray, old: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The pavement model (mean, covariance) of the features under ``mask``; with ``old``,
    moved only :data:`MODEL_RATE` of the way from it (one frame's mistakes do not feed on
    themselves)."""
    x = feat[mask].reshape(-1, feat.shape[-1]).astype(np.float64)
    mu, cov = x.mean(0), np.cov(x.T)
    if old is not None:
        mu = old[0] + MODEL_RATE * (mu - old[0])
        cov = old[1] + MODEL_RATE * (cov - old[1])
    return mu, cov


def _inverse(model: tuple[np.ndarray, np.ndarray], floor: tuple[float, ...]) -> np.ndarray:
    return np.linalg.inv(model[1] + np.diag(floor))


def pavement(
    feat: np.ndarray, model: tuple[np.ndarray, np.ndarray], floor: tuple[float, ...]
) -> np.ndarray:
    mu, icov = model[0], _inverse(model, floor)
    d = feat.reshape(-1, feat.shape[-1]) - mu
    d2 = np.einsum("ij,jk,ik->i", d, icov, d).reshape(feat.shape[:2])
    m = (d2 < MAX_D2).astype(np.uint8)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    return m.astype(bool)


def runs(row: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) column of each run of True in ``row``."""
    d = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


def scan(
    mask: np.ndarray, start: tuple[int, int] | None
) -> tuple[list[int], list[tuple[int, int]]]:
    """Rows (half size, bottom first) and the path's run in each, up from the bottom row.

    A row with no run that continues the one below (a joint between slabs, a leaf) is skipped,
    up to :data:`MAX_GAP` rows; a run that suddenly widens on one side (a kerb, a pad or a car
    park joining the path) is cut back to the path's edge on that side, for at most
    :data:`MAX_MERGE` rows in a row: longer, and the path is taken to end where it began.
    ``start`` is the path's run on the bottom row of the frame segmented before (None: the
    widest run near the middle); the bottom row's run is held within
    :data:`BOTTOM_SLACK` of it.
    """
    h = mask.shape[0]
    rows: list[int] = []
    spans: list[tuple[int, int]] = []
    prev: tuple[int, int] | None = None
    gap = merged = 0
    for y in range(h - 1, -1, -1):
        cand = runs(mask[y])
        if prev is None:
            if start is None:
                mid = mask.shape[1] / 2
                near = [r for r in cand if r[0] - 8 <= mid <= r[1] + 8]
                if not near:
                    break
                run = max(near, key=lambda r: r[1] - r[0])
            else:
                a, b = start
                over = [r for r in cand if r[0] <= b and r[1] >= a]
                if not over:
                    break
                run = max(over, key=lambda r: min(r[1], b) - max(r[0], a))
                lo, hi = max(run[0], a - BOTTOM_SLACK), min(run[1], b + BOTTOM_SLACK)
                # The path's width on the bottom row changes slowly; a run that grew wider
                # has met a pad or a kerb on the side that moved out most: held there.
                extra = (hi - lo) - (BOTTOM_GROW * (b - a) + 1)
                if extra > 0:
                    if a - lo > hi - b:
                        lo += int(np.ceil(extra))
                    else:
                        hi -= int(np.ceil(extra))
                run = (lo, hi)
        else:
            over = [r for r in cand if r[0] <= prev[1] and r[1] >= prev[0]]
            run = max(over, key=lambda r: min(r[1], prev[1]) - max(r[0], prev[0]), default=None)
            if run is not None:
                slack = 1 + gap
                lo, hi = run
                if prev[0] - lo > slack:
                    lo = prev[0] - 1
                if hi - prev[1] > slack:
                    hi = prev[1] + 1
                merged = merged + 1 if (lo, hi) != run else 0
                if merged > MAX_MERGE:
                    del rows[-MAX_MERGE:], spans[-MAX_MERGE:]
                    break
                run = (lo, hi)
            if run is None or run[1] - run[0] + 1 < MIN_RUN:
                gap += 1
                if gap > MAX_GAP:
                    break
                continue
        if run[1] - run[0] + 1 < MIN_RUN:
            break
        rows.append(y)
        spans.append(run)
        prev, gap = run, 0
    return rows, spans


def frame_truth(
    rows: list[int], spans: list[tuple[int, int]], gx: np.ndarray | None = None
) -> FrameTruth | None:
    """A frame's truth from the scan's runs; given ``gx`` (the frame's :func:`x_gradient`),
    each run's ends are first moved to the pavement's boundary (:func:`boundary_edges`)."""
    if len(rows) < 10:
        return None
    r = np.array(rows, float)
    lo = np.array([s[0] for s in spans], float)
    hi = np.array([s[1] + 1 for s in spans], float)  # the run's right edge
    if gx is not None:
        lo, hi = boundary_edges(gx, rows, lo, hi)
    # Each edge as a smooth curve of the row: a robust polynomial (slab joints, leaves over
    # the edge and shadows make a run's ends wobble; the edges of a paved path do not).
    raw_lo, raw_hi = lo, hi
    lo, hi = robust_poly(r, lo), robust_poly(r, hi)
    if not plausible(r, lo, hi):
        return None
    ys = (r + 0.5) * SCALE - 0.5
    return FrameTruth(
        ys,
        (lo + hi) / 2 * SCALE - 0.5,
        lo * SCALE - 0.5,
        hi * SCALE - 0.5,
        raw_lo * SCALE - 0.5,
        raw_hi * SCALE - 0.5,
    )


def x_gradient(gray: np.ndarray) -> np.ndarray:
    """|d/dx| of a gray frame, averaged over 5 rows (source pixels): a boundary running up
    the frame is a ridge of it; slab joints, across the path, are not."""
    g = gray.astype(np.float32)
    return cv2.blur(np.abs(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)), (1, 5))


def boundary_edges(
    gx: np.ndarray, rows: list[int], lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The runs' ends ``lo``, ``hi`` (half size, one per row of ``rows``) moved to the
    pavement's boundary: on each side the strongest ridge of ``gx`` from
    :data:`BOUNDARY_IN` px inside to :data:`BOUNDARY_OUT` px outside the end (source px),
    placed between pixels by a parabola through its top, where it is
    :data:`BOUNDARY_STRONG` times the median gradient inside the run (the pavement's own
    texture, plus one); elsewhere the end stands.

    The colour model's run stops short of the boundary where the pavement's border is
    shaded or sunlit, a shade off its middle: in walk a's frame 100, row 400, for one, the
    committed right edge stands at 542 and the paving ends at 560 (seen at 3x)."""
    h, w = gx.shape
    out_lo, out_hi = lo.astype(float).copy(), hi.astype(float).copy()
    for k, y in enumerate(rows):
        prof = gx[min(h - 1, int(round((y + 0.5) * SCALE - 0.5)))]
        x_lo, x_hi = lo[k] * SCALE - 0.5, hi[k] * SCALE - 0.5
        inner = prof[int(x_lo) + 6 : int(x_hi) - 6]
        floor = BOUNDARY_STRONG * ((float(np.median(inner)) if len(inner) > 5 else 0.0) + 1.0)
        for x0, side, out in ((x_lo, -1, out_lo), (x_hi, 1, out_hi)):
            near, far = x0 - side * BOUNDARY_IN, x0 + side * BOUNDARY_OUT
            a, b = max(1, int(round(min(near, far)))), min(w - 2, int(round(max(near, far))))
            if b <= a:
                continue
            x = a + int(np.argmax(prof[a : b + 1]))
            if prof[x] < floor:
                continue
            left, mid, right = prof[x - 1], prof[x], prof[x + 1]
            curve = left - 2 * mid + right
            sub = 0.5 * (left - right) / curve if curve < 0 else 0.0
            out[k] = (x + sub + 0.5) / SCALE
    return out_lo, out_hi


def robust_poly(r: np.ndarray, v: np.ndarray, rounds: int = 3) -> np.ndarray:
    """``v(r)`` fitted by a polynomial (cubic over 40 rows or more, else quadratic), refitted
    without the points more than 2.5 robust sigmas off it; evaluated at ``r``."""
    deg = 3 if len(r) >= 40 else 2
    t = (r - r.mean()) / max(np.ptp(r), 1.0)
    keep = np.ones(len(r), bool)
    for _ in range(rounds):
        c = np.polyfit(t[keep], v[keep], deg)
        res = v - np.polyval(c, t)
        sigma = 1.4826 * np.median(np.abs(res[keep])) + 0.5
        new = np.abs(res) <= 2.5 * sigma
        if new.sum() < deg + 2 or (new == keep).all():
            break
        keep = new
    return np.polyval(c, t)


def plausible(r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether fitted edges look like a path seen from it: at least :data:`MIN_ROWS` rows,
    and a width that does not grow going up (perspective narrows it; growth is a pad or a
    gravel bed taken for path, or an edge pulled in by a shadow lower down)."""
    if np.ptp(r) < MIN_ROWS:
        return False
    width = hi - lo
    return bool((width[1:] <= np.minimum.accumulate(width)[:-1] * 1.1 + 3).all())


def segment_walk(
    video: Path,
    backwards: bool = False,
    floor: tuple[float, ...] = (1500.0, 1.0, 1.0, 1.0),
    limit: int | None = None,
    boundary: bool = False,
) -> dict[int, FrameTruth]:
    """Each frame's truth, segmenting from the first frame to the last (or the other way);
    ``limit``: only the first that many frames of the video; ``boundary``: the runs' ends
    moved to the pavement's boundary (:func:`boundary_edges`)."""
    out: dict[int, FrameTruth] = {}
    with open_frames(video) as src:
        model = None
        start: tuple[int, int] | None = None
        n = src.info.frame_count if limit is None else min(limit, src.info.frame_count)
        # Each frame's features, and its gray for the boundaries when asked (a frame's
        # gradient is made when its truth is); each frame decoded once.
        feats, grays = [], [] if boundary else None
        for f in range(n):
            bgr = src.read(f)
            feats.append(features(bgr))
            if grays is not None:
                grays.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
        order = range(len(feats))
        for f in reversed(order) if backwards else order:
            feat = feats[f]
            hh, ww = feat.shape[:2]
            if model is None:
                seed = np.zeros((hh, ww), bool)
                seed[int(hh * 0.85) :, int(ww * 0.45) : int(ww * 0.55)] = True
                model = fit(feat, seed)
            mask = pavement(feat, model, floor)
            rows, spans = scan(mask, start)
            t = frame_truth(rows, spans, x_gradient(grays[f]) if grays is not None else None)
            if t is None:
                continue
            out[f] = t
            start = spans[0]
            # Next frame's model: this frame's path pixels in the lower half.
            # The next frame's model: the middle 60 % of this frame's path in the lower half.
            fit_mask = np.zeros((hh, ww), bool)
            for y, (a, b) in zip(rows, spans, strict=True):
                inset = int(0.2 * (b - a))
                if y >= hh // 2:
                    fit_mask[y, a + inset : b + 1 - inset] = True
            fit_mask &= mask
            if fit_mask.sum() > 200:
                model = fit(feat, fit_mask, model)
    return out


def truth_line(t: FrameTruth, n: int = 10) -> np.ndarray:
    """``n`` points at equal arc length along the centre line, bottom row to visible top."""
    line = np.stack([t.centre, t.rows], axis=1)
    return point_at_fraction(line, np.linspace(0, 1, n))


def write_outputs(name: str, truth: dict[int, FrameTruth], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"{name}.centre.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["frame", "y", "x", "left", "right"])
        for f, t in sorted(truth.items()):
            for i in range(0, len(t.rows), ROW_STEP // SCALE):
                wr.writerow(
                    [f] + [f"{v:.1f}" for v in (t.rows[i], t.centre[i], t.left[i], t.right[i])]
                )
    labels = Labels()
    for f, t in truth.items():
        pts = truth_line(t)
        labels.set(
            f,
            FrameLabel(
                (
                    PathLabel(
                        tuple(map(tuple, pts.round(2).tolist())), tuple(range(len(pts))), "manual"
                    ),
                )
            ),
        )
    write_labels(out / f"{name}.truth.csv", labels)


def read_centre(path: Path) -> dict[int, np.ndarray]:
    """A ``<walk>.centre.csv`` as :func:`write_outputs` writes it: by frame, its rows as an
    array of (y, x, left, right)."""
    out: dict[int, list[list[float]]] = {}
    with open(path, newline="") as fh:
        for i, r in enumerate(csv.DictReader(fh), start=2):
            try:
                out.setdefault(int(r["frame"]), []).append(
                    [float(r[k]) for k in ("y", "x", "left", "right")]
                )
            except (KeyError, TypeError, ValueError) as exc:
                raise SystemExit(
                    f"{path}:{i}: expected frame,y,x,left,right numbers, got {dict(r)} ({exc})"
                ) from None
    return {f: np.array(v) for f, v in out.items()}


def contact_sheet(video: Path, truth: dict[int, FrameTruth], path: Path, every: int = 15) -> None:
    tiles = []
    with open_frames(video) as src:
        for f in range(0, src.info.frame_count, every):
            img = src.read(f).copy()
            t = truth.get(f)
            if t is not None:
                for xs, colour in ((t.left, (0, 200, 255)), (t.right, (0, 200, 255)),
                                   (t.centre, (255, 0, 255))):  # fmt: skip
                    pts = np.stack([xs, t.rows], 1).round().astype(np.int32)
                    cv2.polylines(img, [pts], False, colour, 2)
                pts = truth_line(t).round().astype(np.int32)
                for p in pts:
                    cv2.circle(img, tuple(int(v) for v in p), 4, (0, 0, 255), -1)
            cv2.putText(img, f"{f}", (10, 40), cv2.FONT_HERSHEY_SIMPLEX, 1.2, (0, 0, 0), 5)
            cv2.putText(img, f"{f}", (10, 40), cv2.FONT_HERSHEY_SIMPLEX, 1.2, (255, 255, 255), 2)
            tiles.append(cv2.resize(img, (424, 240), interpolation=cv2.INTER_AREA))
    cols = 5
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i : i + cols]) for i in range(0, len(tiles), cols)]
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.vstack(rows))


def main() -> None:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--walks", type=Path, default=here.parents[1] / "shared" / "data" / "walks")
    ap.add_argument("--out", type=Path, default=here / "truth")
    ap.add_argument("--sheet", type=Path, help="write contact sheets into this folder")
    ap.add_argument(
        "--edges",
        choices=("run", "boundary"),
        default="run",
        help="run: the edges where the colour model's run ends (the committed truth); "
        "boundary: moved to the pavement's boundary (boundary_edges; a check of the "
        "truth's edges, write it to another --out)",
    )
    args = ap.parse_args()
    for name, settings in WALKS.items():
        video = args.walks / f"{name}.mp4"
        truth = segment_walk(video, **settings, boundary=args.edges == "boundary")
        with open_frames(video) as src:
            n = src.info.frame_count
        tops = np.array([t.top for t in truth.values()])
        print(
            f"{name}: {len(truth)}/{n} frames with a path; visible top row median "
            f"{np.median(tops):.0f} (p10 {np.percentile(tops, 10):.0f}, "
            f"p90 {np.percentile(tops, 90):.0f})"
        )
        for a, b in EXCLUDED.get(name, []):
            for f in range(a, b + 1):
                truth.pop(f, None)
        print(f"{name}: {len(truth)} frames of truth written (excluded by eye: {EXCLUDED[name]})")
        write_outputs(name, truth, args.out)
        if args.sheet:
            contact_sheet(video, truth, args.sheet / f"{name}.sheet.png")


if __name__ == "__main__":
    main()
