"""The real walks' bottom rows: where the trackers and the truth part ways, and what it costs.

    python bench/bottom_rows.py [--walks ../shared/data/walks] [--seeds 0 1 2 3 4 5]

Most keyframes the simulated annotator makes on the real walks (``bench/effort.py --real``)
are for a line's bottom anchor off the truth by more than 10 px. This prints three things
to say how much of that is the tracker and how much the truth (``bench/truth/``):

1. **One step, by row.** From each frame's true centre line, points on rows 470, 420, 370
   and 320 are tracked one frame by the labeler's tracker (``TrackConfig.robust()``), and
   the truth's two edges on those rows by plain OpenCV LK (31 px window, 4 levels): the
   standard deviation of each one's lateral offset from the truth in the next frame (its
   centre line, its edge, at the row the point went to). Plain LK on the edges, a textured
   boundary, is a tracker of a different kind with nothing of ours in it.
2. **The same at row 470, split** by whether the truth's bottom rows (the lowest 8 source
   rows) are the edges as scanned or the fit's end standing more than 6 px off them (an
   edge hidden by leaves or a shadow, or bending away near a corner of the wide lens: the
   truth there is the robust cubic's extrapolation, see ``bench/walk_truth.py``).
3. **What the bottom rows cost the person**: the default annotator over the seeds, judging
   drift over the whole line (as ``bench/effort.py``) and, as a bound, only over the part
   of the line and of the truth above row 460 or 440 (an oracle that ignores the bottom).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import effort  # noqa: E402
import walk_truth  # noqa: E402

from tuilabel.core.labels import FrameLabel, PathLabel  # noqa: E402
from tuilabel.core.lk import TrackConfig  # noqa: E402
from tuilabel.core.track import propagate  # noqa: E402
from tuilabel.synth.annotator import Habits, SimulatedAnnotator  # noqa: E402

ROWS = (470, 420, 370, 320)
EXTRAPOLATED_PX = 6.0


def x_on_row(line: np.ndarray, y: float) -> float | None:
    """The x of polyline ``line`` (bottom first, rising) on row ``y``, if it spans it."""
    order = np.argsort(line[:, 1])
    ys = line[order, 1]
    if not ys[0] <= y <= ys[-1] + 0.5:
        return None
    return float(np.interp(y, ys, line[order, 0]))


def one_step(src, dense, frames, first: int):
    """Per (row, frame): our tracker's lateral error at the next frame."""
    cfg = TrackConfig.robust()
    out: dict[tuple[int, int], float] = {}
    for g in sorted(frames):
        if g + 1 not in dense:
            continue
        xs = [x_on_row(dense[g], y) for y in ROWS]
        keep = [i for i, x in enumerate(xs) if x is not None]
        if len(keep) < 2:
            continue
        xy = np.array([[xs[i], ROWS[i]] for i in keep])
        start = FrameLabel.placed([PathLabel.from_xy(xy, keep, "manual")])
        run = propagate(src, g, start, 1, cfg)
        if g + 1 not in run.frames:
            continue
        path = run.frames[g + 1].paths[0]
        for pid, (x, y) in zip(path.ids, path.xy, strict=True):
            x1 = x_on_row(dense[g + 1], y)
            if x1 is not None:
                out[ROWS[pid], g + first] = x - x1
    return out


def edges_one_step(src, truth: dict[int, walk_truth.FrameTruth], frames, first: int):
    """Per (row, frame): plain LK's lateral error on the truth's left and right edges."""
    out: dict[tuple[int, int], tuple[float, float]] = {}
    for g in frames:
        if g + 1 not in frames:
            continue
        a, b = truth.get(g + first), truth.get(g + first + 1)
        if a is None or b is None:
            continue
        ra, rb = a.rows[::-1], b.rows[::-1]  # rising, for np.interp
        pts, rows = [], []
        for y in ROWS:
            if ra[0] <= y <= ra[-1] and rb[0] <= y <= rb[-1]:
                pts += [(np.interp(y, ra, a.left[::-1]), y), (np.interp(y, ra, a.right[::-1]), y)]
                rows.append(y)
        if not pts:
            continue
        p0 = np.array(pts, np.float32).reshape(-1, 1, 2)
        p1, ok, _ = cv2.calcOpticalFlowPyrLK(
            src.gray(g), src.gray(g + 1), p0, None, winSize=(31, 31), maxLevel=4
        )
        p1, ok = p1.reshape(-1, 2), ok.reshape(-1).astype(bool)
        for k, y in enumerate(rows):
            (lx, ly), (rx, ry) = p1[2 * k], p1[2 * k + 1]
            if ok[2 * k] and ok[2 * k + 1]:
                el = lx - np.interp(ly, rb, b.left[::-1])
                er = rx - np.interp(ry, rb, b.right[::-1])
                out[y, g + first] = (float(el), float(er))
    return out


def _on_row(
    results: dict, y: int, frames: set[int] | None = None, inside: bool = True
) -> np.ndarray:
    """The values of ``results`` ((row, frame) -> value) on row ``y``: given ``frames``,
    only of the frames in it (``inside``) or only of those not in it."""
    return np.array(
        [
            v
            for (r, f), v in results.items()
            if r == y and (frames is None or (f in frames) == inside)
        ]
    )


class _AboveRow(SimulatedAnnotator):
    """The default annotator judging drift only above row ``cut`` (a bound, not a person)."""

    cut = np.inf

    def _drift_path(self, xy, line):
        keep, above = xy[:, 1] <= self.cut, line[line[:, 1] <= self.cut]
        if keep.sum() < 1 or len(above) < 2:
            return super()._drift_path(xy, line)
        return super()._drift_path(xy[keep], above)


def person_cost(walks: Path, seeds, cut: float) -> tuple[float, float]:
    """Keyframes per 100 frames and seconds a frame (K = 0.28) over the walks and seeds."""
    keyframes = frames = 0
    seconds = 0.0
    for _, src, truth, dense in effort.real_walks(walks):
        for seed in seeds:
            ann = _AboveRow(Habits(seed=seed), TrackConfig.robust(), dense)
            ann.cut = cut
            _, done = ann.label(src, truth)
            keyframes += done.keyframes
            frames += done.frames
            seconds += done.time().total_s
    return 100.0 * keyframes / frames, seconds / frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--walks", type=Path, default=HERE.parents[1] / "shared" / "data" / "walks")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    args = ap.parse_args()
    print("1-2. one frame's step from the truth: sd of the lateral offset from it (px)")
    for name, src, _, dense in effort.real_walks(args.walks):
        full = walk_truth.segment_walk(args.walks / f"{name}.mp4", **walk_truth.WALKS[name])
        first = src.first
        frames = set(dense)
        ours = one_step(src, dense, frames, first)
        plain = edges_one_step(src, full, frames, first)
        print(f"{name}:")
        print("   row  ours (centre)  plain LK (left edge, right edge)")
        for y in ROWS:
            o, e = _on_row(ours, y), _on_row(plain, y).reshape(-1, 2)
            if len(o) and len(e):
                print(f"   {y}  {o.std():6.2f}         {e[:, 0].std():5.2f}, {e[:, 1].std():5.2f}")
        extrapolated = {f for f, t in full.items() if t.bottom_extrapolation() > EXTRAPOLATED_PX}
        print(
            f"   bottom rows extrapolated > {EXTRAPOLATED_PX:g} px from the scanned edge: "
            f"{len(extrapolated)} of {len(full)} frames"
        )
        # a step from frame f sees the truth's bottom extrapolated at f or at f + 1
        touched = extrapolated | {f - 1 for f in extrapolated}
        for label, pick in (("edges as scanned", False), ("extrapolated", True)):
            v = _on_row(ours, ROWS[0], touched, pick)
            e = _on_row(plain, ROWS[0], touched, pick).reshape(-1, 2)
            if len(v) and len(e):
                print(
                    f"   row {ROWS[0]}, truth's bottom {label}: {len(v)} steps, ours sd "
                    f"{v.std():.2f} (over 2 px: {int((np.abs(v) > 2).sum())}), plain LK "
                    f"{e[:, 0].std():.2f}, {e[:, 1].std():.2f}"
                )
    print(
        "3. the default annotator, drift judged over the line above a row (seeds "
        f"{' '.join(map(str, args.seeds))}):"
    )
    for cut in (np.inf, 460.0, 440.0):
        kf, spf = person_cost(args.walks, args.seeds, cut)
        where = "the whole line" if cut == np.inf else f"above row {cut:g}"
        print(f"   {where:15s} keyframes/100 {kf:.2f}  s/frame {spf:.3f}")


if __name__ == "__main__":
    main()
