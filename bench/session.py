"""A person's labeling session on a real walk, scored against the walk's truth.

    python bench/session.py LABELS [--walk path-walk-a] [--truth bench/truth]
                            [--schema FILE] [--size 848x480]

``LABELS`` is a label file the labeler wrote for one of the real walks
(``../shared/data/walks/``); ``--walk`` names the walk (default: the label file's name up to
the annotator, ``path-walk-a.ann.labels.csv`` -> ``path-walk-a``). Over the frames the
truth covers (``bench/truth/``) this prints what ``bench/effort.py`` prints for the
simulated annotator, so that a person's figures stand next to the model's:

- keyframes per 100 frames (the label file's manual frames in that span);
- mean IoU as ``bench/effort.py`` scores it (the polygons of the labeled lines and of the
  true centre line, the labeler's path shape) and its 5th percentile;
- the same IoU with both polygons cut at the truth's visible top: the truth stops where the
  pavement narrows to a few pixels (median row 222 of 480 in walk a, 284 in walk b), and
  a person who labels the path further up than that is not wrong there;
- the line's lateral offset from the true centre line on a few rows (mean of its size, 95th
  percentile);
- from the schema file (default ``schema.csv`` beside the label file), the row of this
  annotator and video: active seconds and keys per frame, as ``tuilabel stats`` prints them
  (over the whole video, as the labeler counts them), and their ratio to the thesis's
  0.31 s a frame.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from shapely.geometry import box

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bottom_rows import x_on_row  # noqa: E402
from effort import TRUTH, WALKS, real_truth  # noqa: E402

from tuilabel.core.errors import TuilabelError  # noqa: E402
from tuilabel.core.geometry import PathShape, frame_polygon  # noqa: E402
from tuilabel.core.labels import Labels, read_labels  # noqa: E402
from tuilabel.core.schema import read_schema  # noqa: E402
from tuilabel.synth.annotator import compare_with_truth  # noqa: E402
from tuilabel.synth.timemodel import THESIS_SECONDS_PER_FRAME  # noqa: E402

ROWS = (475, 440, 400, 350, 300)  # where the lateral offset is printed


def _x_at(line: np.ndarray, y: float) -> float:
    """The line's x on row ``y`` (NaN where it does not reach that row)."""
    x = x_on_row(line, y)
    return float("nan") if x is None else x


def score(labels: Labels, truth: Labels, dense: dict[int, np.ndarray], size_wh) -> dict:
    """A label file's figures over the frames ``truth`` covers (``dense``: frame -> the true
    centre line, bottom first): keyframes per 100 frames, IoU (as bench/effort.py, and cut
    at the truth's top), lateral offsets by row (:data:`ROWS`)."""
    shape = PathShape.for_size(size_wh)
    frames = sorted(truth.frames)
    cut, offsets = [], {r: [] for r in ROWS}
    for f in frames:
        lab = labels.get(f)
        line = dense.get(f)
        if line is None:
            line = truth[f].paths[0].xy
        drawn = lab.drawn if lab is not None else {}
        if 0 not in drawn:
            cut.append(0.0)
            continue
        xy = drawn[0].xy
        below = box(0, float(line[:, 1].min()), size_wh[0], size_wh[1])
        tp = frame_polygon([line], shape).intersection(below)
        lp = frame_polygon([q.xy for q in drawn.values()], shape).intersection(below)
        union = tp.union(lp).area
        cut.append(tp.intersection(lp).area / union if union > 0 else 0.0)
        for r in ROWS:
            offsets[r].append(_x_at(xy, r) - _x_at(line, r))
    q = compare_with_truth(labels, truth, size_wh, dense)
    keyframes = sum(1 for f in frames if f in labels and labels[f].is_keyframe)
    return {
        "frames": len(frames),
        "labeled": int(q["labeled_frames"]),
        "keyframes_per_100": 100.0 * keyframes / len(frames),
        "iou": q["mean_iou"],
        "iou_p5": q["p5_iou"],
        "iou_cut": float(np.mean(cut)),
        "iou_cut_p5": float(np.percentile(cut, 5)),
        "offsets": {r: np.abs(np.array(v, float)) for r, v in offsets.items()},
    }


def walk_of(labels_path: Path) -> str:
    """``path-walk-a.ann.labels.csv`` -> ``path-walk-a``."""
    name = labels_path.name
    for walk in WALKS:
        if name.startswith(walk + "."):
            return walk
    raise SystemExit(f"{labels_path}: not a label file of {' or '.join(WALKS)}; give --walk")


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    return w, h


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("labels", type=Path)
    ap.add_argument("--walk", help="the walk's name (default: from the label file's name)")
    ap.add_argument("--truth", type=Path, default=TRUTH, help="folder of <walk>.truth.csv")
    ap.add_argument("--schema", type=Path, help="schema file (default: beside the labels)")
    ap.add_argument("--size", type=_size, default=(848, 480), help="video size (848x480)")
    args = ap.parse_args(argv)

    walk = args.walk or walk_of(args.labels)
    try:
        truth, dense = real_truth(walk, args.truth)
        s = score(read_labels(args.labels), truth, dense, args.size)
    except TuilabelError as e:  # a bad or missing file: its one line, no traceback
        raise SystemExit(str(e)) from None
    first, last = min(truth.frames), max(truth.frames)
    print(f"{args.labels} against {walk}'s truth, frames {first}-{last} ({s['frames']} frames)")
    print(f"  labeled {s['labeled']} of them; keyframes {s['keyframes_per_100']:.2f} per 100")
    print(f"  IoU (as bench/effort.py) {s['iou']:.3f}, p5 {s['iou_p5']:.3f}")
    print(f"  IoU cut at the truth's top {s['iou_cut']:.3f}, p5 {s['iou_cut_p5']:.3f}")
    for r, v in s["offsets"].items():
        v = v[np.isfinite(v)]
        if len(v):
            p95 = np.percentile(v, 95)
            print(f"  row {r}: off the true centre by {v.mean():.1f} px (p95 {p95:.1f})")
    stem, _, annotator = args.labels.name.removesuffix(".labels.csv").rpartition(".")
    schema = args.schema or args.labels.with_name("schema.csv")
    rows = [
        r for r in read_schema(schema) if r.annotator == annotator and Path(r.video).stem == stem
    ]
    for r in rows:
        per = r.active_seconds / r.frames if r.frames else float("nan")
        keys = f", {r.keys / r.frames:.2f} keys" if r.keys is not None and r.frames else ""
        print(
            f"  schema ({schema}): {r.video}, {r.frames} frames: {per:.3f} s active{keys} "
            f"a frame, x thesis {THESIS_SECONDS_PER_FRAME / per:.2f}"
        )


if __name__ == "__main__":
    main()
