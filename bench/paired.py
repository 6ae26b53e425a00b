"""Two code states compared on the same simulated-annotator runs: paired differences.

    python bench/paired.py BEFORE.csv AFTER.csv [--resamples 20000]

Each file is ``bench/effort.py --rows`` of one code state. A run is matched with the run of
the other file that has the same walk (or synthetic trouble), seed, tracker, tolerance and
habit of laying points. Keyframe counts move with any small change to a tracker, seed by
seed and chaotically, so a difference means something only against the spread of the
seeds: for each walk (and for both real walks together) and tracker, this prints

* keyframes per 100 frames before and after, and their difference (after - before);
* a 95% bootstrap confidence interval of that difference, resampling the matched runs;
* on how many runs after had more keyframes, and on how many fewer;
* the mean IoU with the truth before and after, its difference and its interval;
* where both files carry it (``effort.py --rows`` since the time model), a person's
  estimated seconds per frame (K = 0.28), pooled over the frames, with its difference and
  interval.

A difference whose interval holds 0 is one these seeds cannot tell from chance.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

KEY = ("trouble", "seed", "config", "tolerance", "lay")
FIGURES = ("frames", "keyframes", "mean_iou")
#: Figures compared where both files have them (older rows files do not).
OPTIONAL = ("seconds_per_frame",)


class RowsError(Exception):
    """A rows file that cannot be compared; the message names the file and line."""


def read_rows(path: Path) -> dict[tuple[str, ...], dict[str, float]]:
    """A ``--rows`` file: its runs by (trouble, seed, config, tolerance, lay)."""
    try:
        fh = open(path, newline="")
    except OSError as e:
        raise RowsError(f"{path}: cannot read ({e.strerror})") from None
    with fh:
        reader = csv.DictReader(fh)
        missing = [c for c in KEY + FIGURES if c not in (reader.fieldnames or ())]
        if missing:
            raise RowsError(
                f"{path}: no column {', '.join(missing)} (expected the header that "
                "bench/effort.py --rows writes)"
            )
        have = FIGURES + tuple(c for c in OPTIONAL if c in (reader.fieldnames or ()))
        runs: dict[tuple[str, ...], dict[str, float]] = {}
        for row in reader:
            line = reader.line_num
            key = tuple(row[c] for c in KEY)
            if key in runs:
                raise RowsError(f"{path}: line {line}: a second run of {', '.join(key)}")
            runs[key] = {}
            for c in have:
                try:
                    runs[key][c] = float(row[c])
                except (TypeError, ValueError):
                    raise RowsError(
                        f"{path}: line {line}: {c} = {row[c]!r}, expected a number"
                    ) from None
            if runs[key]["frames"] <= 0:
                raise RowsError(f"{path}: line {line}: frames = {row['frames']}, expected > 0")
    return runs


@dataclass(frozen=True)
class Paired:
    """One group's comparison: keyframes per 100 frames and mean IoU, before and after."""

    runs: int
    kf_before: float
    kf_after: float
    kf_ci: tuple[float, float]  # of kf_after - kf_before
    worse: int  # runs with more keyframes after
    better: int
    iou_before: float
    iou_after: float
    iou_ci: tuple[float, float]
    #: Seconds per frame (pooled over the frames) before, after, and the interval of the
    #: difference; None where a run lacks the figure.
    spf: tuple[float, float, tuple[float, float]] | None = None

    @property
    def kf_diff(self) -> float:
        return self.kf_after - self.kf_before

    @property
    def iou_diff(self) -> float:
        return self.iou_after - self.iou_before


def compare(
    before: list[dict[str, float]],
    after: list[dict[str, float]],
    resamples: int = 20000,
    seed: int = 0,
) -> Paired:
    """Matched runs (``before[i]`` with ``after[i]``, the same frames): keyframes per 100
    frames pooled over the runs (all keyframes over all frames, as bench/effort.py prints
    them), mean IoU averaged over the runs, and percentile bootstrap intervals of both
    differences, resampling the runs with replacement."""
    if not before or len(before) != len(after):
        raise ValueError("compare needs as many runs after as before, at least one")
    frames = np.array([r["frames"] for r in before])
    kb = np.array([r["keyframes"] for r in before])
    ka = np.array([r["keyframes"] for r in after])
    ib = np.array([r["mean_iou"] for r in before])
    ia = np.array([r["mean_iou"] for r in after])
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, len(frames), size=(resamples, len(frames)))
    kf_boot = 100 * (ka - kb)[pick].sum(axis=1) / frames[pick].sum(axis=1)
    iou_boot = (ia - ib)[pick].mean(axis=1)
    spf = None
    if all("seconds_per_frame" in r for r in before + after):
        # Seconds, not seconds per frame, are what add up over runs.
        sb = frames * np.array([r["seconds_per_frame"] for r in before])
        sa = frames * np.array([r["seconds_per_frame"] for r in after])
        boot = (sa - sb)[pick].sum(axis=1) / frames[pick].sum(axis=1)
        spf = (
            float(sb.sum() / frames.sum()),
            float(sa.sum() / frames.sum()),
            tuple(np.percentile(boot, [2.5, 97.5]).tolist()),
        )
    return Paired(
        runs=len(frames),
        kf_before=100 * kb.sum() / frames.sum(),
        kf_after=100 * ka.sum() / frames.sum(),
        kf_ci=tuple(np.percentile(kf_boot, [2.5, 97.5]).tolist()),
        worse=int((ka > kb).sum()),
        better=int((ka < kb).sum()),
        iou_before=float(ib.mean()),
        iou_after=float(ia.mean()),
        iou_ci=tuple(np.percentile(iou_boot, [2.5, 97.5]).tolist()),
        spf=spf,
    )


def groups(
    before: dict[tuple[str, ...], dict[str, float]],
    after: dict[tuple[str, ...], dict[str, float]],
) -> dict[tuple[str, str, str, str], list[tuple[str, ...]]]:
    """The matched runs' keys by (walk or trouble, tracker, tolerance, lay); the real walks
    also together, as "both walks"."""
    out: dict[tuple[str, str, str, str], list[tuple[str, ...]]] = {}
    for key in sorted(set(before) & set(after), key=lambda k: (k[0], k[2], k[3], k[4], k[1])):
        trouble, _, config, tol, lay = key
        out.setdefault((trouble, config, tol, lay), []).append(key)
        if trouble.startswith("path-walk"):
            out.setdefault(("both walks", config, tol, lay), []).append(key)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--resamples", type=int, default=20000)
    args = ap.parse_args(argv)
    try:
        before, after = read_rows(args.before), read_rows(args.after)
    except RowsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for key in set(before) & set(after):
        if before[key]["frames"] != after[key]["frames"]:
            print(
                f"error: {', '.join(key)}: {before[key]['frames']:g} frames in {args.before}, "
                f"{after[key]['frames']:g} in {args.after}: not the same walk",
                file=sys.stderr,
            )
            return 2
    alone = len(set(before) ^ set(after))
    by_group = groups(before, after)
    if not by_group:
        print(f"error: no run of {args.before} matches one of {args.after}", file=sys.stderr)
        return 2
    print(
        f"{'walks':12s} {'tracker':7s} {'tol':>4s} {'lay':>3s} {'runs':>4s} "
        f"{'kf/100 before':>13s} {'after':>6s} {'diff':>6s} {'95% CI':>15s} "
        f"{'worse':>5s} {'better':>6s} {'IoU before':>10s} {'after':>6s} {'diff':>7s} "
        f"{'95% CI':>17s}"
    )
    for (trouble, config, tol, lay), keys in by_group.items():
        p = compare([before[k] for k in keys], [after[k] for k in keys], args.resamples)
        print(
            f"{trouble:12s} {config:7s} {float(tol):4g} {lay:>3s} {p.runs:4d} "
            f"{p.kf_before:13.2f} {p.kf_after:6.2f} {p.kf_diff:+6.2f} "
            f"[{p.kf_ci[0]:+6.2f}, {p.kf_ci[1]:+6.2f}] {p.worse:5d} {p.better:6d} "
            f"{p.iou_before:10.4f} {p.iou_after:6.4f} {p.iou_diff:+7.4f} "
            f"[{p.iou_ci[0]:+7.4f}, {p.iou_ci[1]:+7.4f}]"
            + (
                f"  s/frame {p.spf[0]:.3f} -> {p.spf[1]:.3f} {p.spf[1] - p.spf[0]:+.3f} "
                f"[{p.spf[2][0]:+.3f}, {p.spf[2][1]:+.3f}]"
                if p.spf is not None
                else ""
            )
        )
    if alone:
        print(f"{alone} run(s) in only one of the files, left out")
    return 0


if __name__ == "__main__":
    sys.exit(main())
