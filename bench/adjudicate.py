"""The adjudication benchmark: two simulated annotators, one simulated adjudicator.

    python bench/adjudicate.py [--seconds 10] [--seeds 0 1 2] [--size 1280x720]
                               [--below 0.9] [--troubles plain troubles fork] [--tiny]
    python bench/adjudicate.py --real [--walks ../shared/data/walks] [--seeds 0 1 2]

On each rendered walk (``tuilabel.synth``: plain, with the thesis's troubles, with a fork)
two simulated annotators label the video with the robust tracker, as ``bench/effort.py``'s
does: A with seed S and the default 10 px tolerance, B with seed S + 100 and 12 px (a
little less careful; ``--tolerances A B``). The simulated adjudicator
(``tuilabel.synth.adjudicator``) then runs the adjudicator's own session: frames where A and
B agree at IoU >= ``--below`` are decided as their mean (``auto``); it visits the others
worst first (``n``), takes whichever of A's paths, B's and their mean fits the true path
best (``1``/``2``/``3``), and mends the choice where it still needs it by the careful
annotator's rules (``--no-edit``: never).

Prints per walk and seed the mean IoU with the truth of A, B and the consensus, the frames
decided by hand, those where even the best choice stays below 0.8 IoU (a person would edit
them), and the seconds per frame of the adjudication (Keystroke-Level Model: K = 0.28 s a
key, M = 1.35 s a frame looked at) beside those of the two annotators; then the totals, and
whether the consensus is at least as good as the better annotator on every walk.
``--real``: the same on the real walks, against the truth in ``bench/truth/``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import effort as eb  # noqa: E402

from tuilabel.core.lk import TrackConfig  # noqa: E402
from tuilabel.synth.adjudicator import adjudicate  # noqa: E402
from tuilabel.synth.annotator import Habits, SimulatedAnnotator, compare_with_truth  # noqa: E402
from tuilabel.synth.timemodel import K_AVERAGE, Operators  # noqa: E402

#: The annotators' tolerances (px of drift that makes each correct a frame): A the default
#: person's, B a little less careful (``--tolerances A B``).
TOLERANCES = (10.0, 12.0)
SEED_B = 100  # B's seed: A's plus this


def one_walk(
    src, truth, dense, walk: str, seed: int, below: float, edit: bool, tolerances=TOLERANCES
) -> dict:
    """A and B label ``src``; the adjudicator makes their consensus; the figures."""
    t0 = time.perf_counter()
    out = dict(walk=walk, seed=seed)
    labels = {}
    for who, s, tol in (("a", seed, tolerances[0]), ("b", seed + SEED_B, tolerances[1])):
        ann = SimulatedAnnotator(Habits(seed=s, tolerance_px=tol), TrackConfig.robust(), dense)
        lab, eff = ann.label(src, truth)
        labels[who] = lab
        out[f"iou_{who}"] = compare_with_truth(lab, truth, src.info.size_wh, dense)["mean_iou"]
        out[f"spf_{who}"] = eff.time(Operators(K_AVERAGE)).per_frame
    mend = Habits(seed=seed + 200, tolerance_px=min(tolerances)) if edit else None
    adj = adjudicate(src, labels["a"], labels["b"], truth, below, dense, habits=mend)
    out["iou_consensus"] = compare_with_truth(adj.labels, truth, src.info.size_wh, dense)[
        "mean_iou"
    ]
    out["frames"] = src.info.frame_count
    out["by_hand"] = sum(n for how, n in adj.decided.items() if how != "auto")
    out["auto"] = adj.decided.get("auto", 0)
    out["chose"] = {k: v for k, v in adj.decided.items() if k != "auto"}
    out["to_edit"] = adj.to_edit
    out["keys"] = adj.effort.keystrokes
    out["spf_adjudication"] = adj.effort.time(Operators(K_AVERAGE)).per_frame
    out["seconds"] = time.perf_counter() - t0
    return out


def run_synthetic(seconds, seeds, size, below, troubles, edit=True, tol=TOLERANCES) -> list[dict]:
    rows = []
    for trouble, seed, src, truth, dense in eb.rendered_walks(seconds, seeds, size, troubles):
        rows.append(one_walk(src, truth, dense, trouble, seed, below, edit, tol))
        print(_row(rows[-1]), flush=True)
    return rows


def run_real(walks: Path, seeds, below, edit=True, tol=TOLERANCES) -> list[dict]:
    rows = []
    for name, src, truth, dense in eb.real_walks(walks):
        for seed in seeds:
            rows.append(one_walk(src, truth, dense, name, seed, below, edit, tol))
            print(_row(rows[-1]), flush=True)
    return rows


HEADER = (
    f"{'walk':<12} {'seed':>4} {'IoU A':>6} {'IoU B':>6} {'consensus':>9} {'by hand':>7} "
    f"{'auto':>5} {'to edit':>7} {'s/frame adj':>11} {'A':>6} {'B':>6}  chose"
)


def _row(r: dict) -> str:
    chose = " ".join(f"{k} {v}" for k, v in sorted(r["chose"].items()))
    return (
        f"{r['walk']:<12} {r['seed']:>4} {r['iou_a']:>6.3f} {r['iou_b']:>6.3f} "
        f"{r['iou_consensus']:>9.3f} {r['by_hand']:>7} {r['auto']:>5} {r['to_edit']:>7} "
        f"{r['spf_adjudication']:>11.4f} {r['spf_a']:>6.3f} {r['spf_b']:>6.3f}  {chose}"
    )


def summarise(rows: list[dict]) -> bool:
    """The totals; True when the consensus is at least as good as the better annotator on
    every walk (mean over its seeds) and over all."""
    print()
    print(f"{'walk':<12} {'IoU A':>6} {'IoU B':>6} {'consensus':>9} {'better':>6} "
          f"{'s/frame adj':>11} {'A':>6} {'B':>6}")  # fmt: skip
    ok = True
    walks = list(dict.fromkeys(r["walk"] for r in rows)) + ["all"]
    for w in walks:
        sel = [r for r in rows if w == "all" or r["walk"] == w]

        def mean(k, sel=sel):
            return float(np.mean([r[k] for r in sel]))

        a, b, c = mean("iou_a"), mean("iou_b"), mean("iou_consensus")
        better = max(a, b)
        ok &= c >= better - 1e-9
        print(
            f"{w:<12} {a:>6.4f} {b:>6.4f} {c:>9.4f} {better:>6.4f} "
            f"{mean('spf_adjudication'):>11.4f} {mean('spf_a'):>6.3f} {mean('spf_b'):>6.3f}"
        )
    frames = sum(r["frames"] for r in rows)
    hand = sum(r["by_hand"] for r in rows)
    print(
        f"\n{hand} of {frames} frames decided by hand ({100 * hand / max(1, frames):.1f} %), "
        f"{sum(r['to_edit'] for r in rows)} of them still below 0.8 IoU with the truth; "
        f"consensus >= the better annotator on every walk: {'yes' if ok else 'NO'}"
    )
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--below", type=float, default=0.9)
    ap.add_argument("--troubles", nargs="+", choices=list(eb.TROUBLES), default=list(eb.TROUBLES))
    ap.add_argument("--tiny", action="store_true", help="1 s, 320x180, one seed (for tests)")
    ap.add_argument(
        "--tolerances",
        type=float,
        nargs=2,
        default=list(TOLERANCES),
        metavar=("A", "B"),
        help="the two annotators' tolerances, px (default 10 12)",
    )
    ap.add_argument(
        "--no-edit",
        action="store_true",
        help="the adjudicator only chooses (1/2/3), never mends a choice",
    )
    ap.add_argument("--real", action="store_true", help="the real walks against bench/truth")
    ap.add_argument(
        "--walks", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/walks"
    )
    args = ap.parse_args()
    print(HEADER)
    if args.real:
        rows = run_real(args.walks, args.seeds, args.below, not args.no_edit, args.tolerances)
    else:
        size = tuple(int(v) for v in args.size.split("x"))
        if args.tiny:
            args.seconds, args.seeds, size = 1.0, [0], (320, 180)
        rows = run_synthetic(
            args.seconds,
            args.seeds,
            size,
            args.below,
            args.troubles,
            not args.no_edit,
            args.tolerances,
        )
    summarise(rows)


if __name__ == "__main__":
    main()
