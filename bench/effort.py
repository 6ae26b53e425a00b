"""The labeling-effort benchmark: what a person must do, measured by a simulated annotator.

    python bench/effort.py [--seconds 10] [--seeds 0 1 2] [--size 1280x720] [--tiny]
    python bench/effort.py --real [--walks ../shared/data/walks] [--seeds 0 1 2]
                           [--tolerance 10 [15 ...]] [--lay N]
    either with [--trackers thesis points ours] [--troubles plain troubles fork] [--rows CSV]

Renders trail walks (``tuilabel.synth``) for several seeds, plain, with the thesis's
troubles (curves, glare, motion blur, obstacles), and with a fork (two paths: the annotator
labels both, the branch first as a distant path), and lets the simulated annotator
(``tuilabel.synth.annotator``) label each through the same core calls the labeler's keys make,
once per tracker configuration:

* ``thesis``: the thesis exactly — plain pyramidal LK, status the only stop rule, no
  forward–backward check, fixed N;
* ``points``: tuilabel's point tracker (``TrackConfig()``: forward–backward check, predicted
  tiled LK) — the thesis's method made robust point by point;
* ``ours``: ``TrackConfig.robust()`` — each point moved by the local ground motion (many
  features, RANSAC), the first point dropped when the second reaches the bottom.

The annotator has the default ``Habits``: up to ten points on a path, 2 px placement noise,
corrects a frame whose drawn line is more than 10 px off the trail, has fewer than three
points, or stops more than 60 px short of either end of the trail, tracks 30 frames per
``t``; the cursor step is the labeler's in a 160x45 terminal (10 px at 1280 wide). Drift and
errors are measured against the true centre line sampled densely (a label file's ten points
cut the corners of a winding trail).

Prints per configuration: manual keyframes per 100 frames, points moved per 100 frames,
keystrokes per frame (default keymap, cursor steps counted one by one), the final labels'
mean and 95th-percentile point error against the truth, and the mean IoU of their polygons
with the truth's and its 5th percentile over the frames (the worst stretch); then the
keyframe ratio thesis / ours measured in the same run.

``--real``: the same annotator on the real walks of ``../shared/data/walks`` against the
truth in ``bench/truth/`` (made by segmentation, not by tracking: see its README), over the
span of frames that has truth. The point error is then the mean lateral distance of the
label points from the true centre line (sampled every 8 rows). ``--tolerance PX``: the
drift (default 10 px) that makes the annotator correct a frame; a larger one trades
keyframes for IoU. Given several (``--tolerance 10 15 20 25``), each is run and summarised,
then a table of the operating points (keyframes per 100 frames and mean IoU of both walks,
per tracker and tolerance) ends with each tracker's fewest keyframes at a mean IoU of at
least 0.90 (on both walks together, and on the worse walk). ``--lay N`` (either mode): the
annotator leaves at least N points on each keyframe's line, inserting ('m') in its longest
segment (``Habits.lay_points``; the default 0 mends only what drifted, which can leave a
line of three points; issue 9's person lays ten).

``--rows CSV`` writes every run as a row. The keyframe counts move with any small change
to a tracker (deterministically, but chaotically, seed by seed), so two code states are
compared on the same seeds, many of them, by ``bench/paired.py BEFORE.csv AFTER.csv``: the
paired difference and its bootstrap confidence interval over the seeds.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from tuilabel.core.frames import FrameSource, open_frames  # noqa: E402
from tuilabel.core.labels import Labels, read_labels  # noqa: E402
from tuilabel.core.lk import TrackConfig  # noqa: E402
from tuilabel.synth import TrailWalk, WalkSpec, write_walk  # noqa: E402
from tuilabel.synth.annotator import Habits, SimulatedAnnotator, compare_with_truth  # noqa: E402
from tuilabel.synth.timemodel import (  # noqa: E402
    K_AVERAGE,
    K_SKILLED,
    M_MENTAL,
    P_POINT,
    R_REACTION,
    THESIS_SECONDS_PER_FRAME,
    Operators,
    estimate,
)

CONFIGS = {"thesis": TrackConfig.thesis(), "points": TrackConfig(), "ours": TrackConfig.robust()}
TROUBLES = {
    "plain": {},
    "troubles": {"curves": True, "glare": True, "blur": True, "obstacles": True},
    "fork": {"fork": True},  # a second trail branches off: two paths to label
}


def rendered_walks(
    seconds: float, seeds: list[int], size: tuple[int, int], troubles: list[str] | None = None
):
    """Each rendered walk (trouble, seed): (trouble, seed, frames, truth, dense truth)."""
    with tempfile.TemporaryDirectory() as tmp:
        for trouble, flags in TROUBLES.items():
            if troubles is not None and trouble not in troubles:
                continue
            for seed in seeds:
                spec = WalkSpec(seconds=seconds, size_wh=size, seed=seed, **flags)
                files = write_walk(spec, tmp, f"w{seed}-{trouble}")
                truth = read_labels(files.truth)
                walk = TrailWalk(spec)
                dense = walk.dense_paths() if spec.fork else walk.dense_truth()
                with open_frames(files.video) as src:
                    yield trouble, seed, src, truth, dense


def run(
    seconds: float,
    seeds: list[int],
    size: tuple[int, int],
    lay: int = 0,
    configs: dict[str, TrackConfig] | None = None,
    troubles: list[str] | None = None,
    habits: dict | None = None,
) -> list[dict]:
    rows = []
    for trouble, seed, src, truth, dense in rendered_walks(seconds, seeds, size, troubles):
        rows += label_with_each_tracker(
            src, truth, dense, trouble, seed, lay=lay, configs=configs, habits=habits
        )
    return rows


def label_with_each_tracker(
    src,
    truth,
    dense,
    trouble: str,
    seed: int,
    tolerance: float = Habits.tolerance_px,
    lay: int = 0,
    configs: dict[str, TrackConfig] | None = None,
    habits: dict | None = None,
) -> list[dict]:
    """The simulated annotator labels ``src`` once per tracker configuration (default: all
    of :data:`CONFIGS`); ``habits``: other :class:`Habits` fields than the defaults."""
    rows = []
    for name, cfg in (CONFIGS if configs is None else configs).items():
        t = time.perf_counter()
        person = Habits(seed=seed, tolerance_px=tolerance, lay_points=lay, **(habits or {}))
        ann = SimulatedAnnotator(person, cfg, dense)
        labels, eff = ann.label(src, truth)
        q = compare_with_truth(labels, truth, src.info.size_wh, dense)
        rows.append(
            dict(
                trouble=trouble,
                seed=seed,
                config=name,
                tolerance=tolerance,
                lay=lay,
                frames=eff.frames,
                keyframes=eff.keyframes,
                moved=eff.points_moved,
                keys=eff.keystrokes,
                decisions=eff.decisions,
                placed=eff.points_placed,
                pointing=eff.pointing,
                watched_s=round(eff.watched_s, 3),
                seconds_per_frame=round(eff.time(Operators(K_AVERAGE)).per_frame, 4),
                seconds_per_frame_skilled=round(eff.time(Operators(K_SKILLED)).per_frame, 4),
                by_kind=eff.by_kind,
                seconds=time.perf_counter() - t,
                **q,
            )
        )
    return rows


TRUTH = Path(__file__).resolve().parent / "truth"
WALKS = ("path-walk-a", "path-walk-b")


class FrameSpan(FrameSource):
    """Frames ``first .. last`` of another source, numbered from 0."""

    def __init__(self, source: FrameSource, first: int, last: int) -> None:
        super().__init__(cache_bytes=0)
        self.source, self.first = source, first
        self.path = source.path
        info = source.info
        self.info = type(info)(last - first + 1, info.fps, info.size_wh)

    def _decode(self, idx: int):
        return self.source.read(self.first + idx)


def real_truth(name: str, folder: Path = TRUTH) -> tuple[Labels, dict[int, np.ndarray]]:
    """A walk's truth lines and its dense centre lines (bottom first), by frame, as
    ``bench/walk_truth.py`` wrote them into ``folder``."""
    from walk_truth import read_centre  # its writer's reader (rows of y, x, left, right)

    truth = read_labels(folder / f"{name}.truth.csv")
    rows = read_centre(folder / f"{name}.centre.csv")
    return truth, {f: v[:, [1, 0]].copy() for f, v in rows.items()}


def run_real(
    walks: Path,
    seeds: list[int],
    tolerance: float = Habits.tolerance_px,
    lay: int = 0,
    configs: dict[str, TrackConfig] | None = None,
    habits: dict | None = None,
    truth_folder: Path = TRUTH,
) -> list[dict]:
    rows = []
    for name, src, truth, dense in real_walks(walks, truth_folder):
        for seed in seeds:
            rows += label_with_each_tracker(
                src, truth, dense, name, seed, tolerance, lay, configs, habits
            )
    return rows


def real_walks(walks: Path, truth_folder: Path = TRUTH):
    """Each real walk over the span its truth covers, numbered from 0: (name, frames,
    truth, dense truth)."""
    for name in WALKS:
        truth, dense = real_truth(name, truth_folder)
        first, last = min(truth.frames), max(truth.frames)
        shifted = Labels({f - first: truth[f] for f in truth.frames})
        dense_s = {f - first: v for f, v in dense.items()}
        with open_frames(walks / f"{name}.mp4") as video:
            yield name, FrameSpan(video, first, last), shifted, dense_s


def _by_walk(rows: list[dict]):
    """Each walk (or synthetic trouble) with its rows; then, for the two real walks, "both"
    with the rows of both."""
    groups = list(dict.fromkeys(r["trouble"] for r in rows))
    for trouble in groups:
        yield trouble, [r for r in rows if r["trouble"] == trouble]
    if len(groups) == 2 and "plain" not in groups:
        yield "both", list(rows)


def summarise(rows: list[dict], target: float = 2.0) -> None:
    print(
        f"{'walks':9s} {'config':7s} {'keyframes/100':>13s} {'moved/100':>9s} "
        f"{'keys/frame':>10s} {'mean err':>8s} {'p95 err':>7s} {'IoU':>6s} {'IoU p5':>6s}"
    )
    names = list(dict.fromkeys(r["config"] for r in rows))
    for trouble, walk_rows in _by_walk(rows):
        per = {}
        for name in names:
            sel = [r for r in walk_rows if r["config"] == name]
            frames = sum(r["frames"] for r in sel)
            kf = 100 * sum(r["keyframes"] for r in sel) / frames
            per[name] = kf
            print(
                f"{trouble:9s} {name:7s} {kf:13.2f} "
                f"{100 * sum(r['moved'] for r in sel) / frames:9.2f} "
                f"{sum(r['keys'] for r in sel) / frames:10.2f} "
                f"{sum(r['mean_error_px'] for r in sel) / len(sel):8.2f} "
                f"{max(r['p95_error_px'] for r in sel):7.2f} "
                f"{sum(r['mean_iou'] for r in sel) / len(sel):6.3f} "
                f"{sum(r['p5_iou'] for r in sel) / len(sel):6.3f}"
            )
        if "ours" not in per:
            continue
        sel = [r for r in walk_rows if r["config"] == "ours"]
        frames = sum(r["frames"] for r in sel)
        kinds: dict[str, int] = {}
        for r in sel:
            for k, v in r["by_kind"].items():
                kinds[k] = kinds.get(k, 0) + v
        print(
            f"{trouble:9s} ours' keys per 100 frames: "
            + ", ".join(f"{k} {100 * v / frames:.1f}" for k, v in sorted(kinds.items()))
        )
        if "thesis" in per:
            print(
                f"{trouble:9s} keyframes thesis / ours = "
                f"{per['thesis'] / max(per['ours'], 1e-9):.2f} (target >= {target:g})"
                + (
                    f"; thesis / points = {per['thesis'] / max(per['points'], 1e-9):.2f}"
                    if "points" in per
                    else ""
                )
            )


def time_table(rows: list[dict]) -> None:
    """A person's estimated time per tracker and walk (``tuilabel.synth.timemodel``): per
    100 frames, the seconds of keystrokes, mental acts, pointing and watching; seconds per
    frame at K = 0.28 (and at 0.20), and how many times faster than the thesis's 0.31."""
    print(
        f"\ntime (Keystroke-Level Model, Card, Moran & Newell 1980: K {K_AVERAGE:g} s a key, "
        f"{K_SKILLED:g} skilled; M {M_MENTAL:g} s a decision; P {P_POINT:g} s a pointing "
        "gesture; watching at the playback speed, 'p' a simple reaction late, "
        f"{R_REACTION:g} s by default, CMN 1983 ch. 2); seconds per 100 frames. M: one per "
        "keyframe, per point moved, per line shifted; 'M placed': s/frame with an M for "
        "every point placed too:"
    )
    print(
        f"{'walks':11s} {'config':7s} {'keys':>5s} {'keys s':>6s} {'M':>5s} {'M s':>5s} "
        f"{'P s':>4s} {'watch s':>7s} {'s/frame':>7s} {'K=0.20':>6s} {'x thesis':>8s} "
        f"{'M placed':>9s}"
    )
    names = list(dict.fromkeys(r["config"] for r in rows))
    for trouble, walk_rows in _by_walk(rows):
        for name in names:
            sel = [r for r in walk_rows if r["config"] == name]
            frames = sum(r["frames"] for r in sel)
            counts = dict(
                frames=frames,
                keystrokes=sum(r["keys"] for r in sel),
                decisions=sum(r["decisions"] for r in sel),
                pointing=sum(r["pointing"] for r in sel),
                watched_s=sum(r["watched_s"] for r in sel),
            )
            avg, skilled = estimate(**counts), estimate(**counts, ops=Operators(K_SKILLED))
            placed = sum(r["placed"] for r in sel)
            strict = estimate(**{**counts, "decisions": counts["decisions"] + placed})
            per = 100 / max(1, frames)
            print(
                f"{trouble:11s} {name:7s} {counts['keystrokes'] * per:5.1f} "
                f"{avg.keys_s * per:6.2f} {counts['decisions'] * per:5.2f} "
                f"{avg.mental_s * per:5.2f} {avg.pointing_s * per:4.2f} "
                f"{avg.watching_s * per:7.2f} {avg.per_frame:7.3f} {skilled.per_frame:6.3f} "
                f"{THESIS_SECONDS_PER_FRAME / avg.per_frame:8.2f} {strict.per_frame:9.3f}"
            )


IOU_FLOOR = 0.90  # the mean IoU with the truth polygons an operating point must keep


def operating_points(by_tolerance: dict[float, list[dict]]) -> None:
    """Per tracker and tolerance: keyframes per 100 frames and mean IoU (both walks, and the
    worse walk's IoU); then each tracker's fewest keyframes at a mean IoU >= IOU_FLOOR."""
    print(
        f"\noperating points (both walks): {'tolerance':>9s} {'config':7s} "
        f"{'keyframes/100':>13s} {'IoU':>6s} {'worse walk IoU':>14s}"
    )
    best: dict[str, dict[str, tuple[float, float, float]]] = {}
    names = list(dict.fromkeys(r["config"] for rows in by_tolerance.values() for r in rows))
    for tol, rows in by_tolerance.items():
        for name in names:
            sel = [r for r in rows if r["config"] == name]
            kf = 100 * sum(r["keyframes"] for r in sel) / sum(r["frames"] for r in sel)
            iou = sum(r["mean_iou"] for r in sel) / len(sel)
            walks = {r["trouble"] for r in sel}
            worse = min(np.mean([r["mean_iou"] for r in sel if r["trouble"] == w]) for w in walks)
            print(f"{'':30s} {tol:9g} {name:7s} {kf:13.2f} {iou:6.3f} {worse:14.3f}")
            for key, q in (("both", iou), ("worse", worse)):
                if q >= IOU_FLOOR and kf < best.setdefault(key, {}).get(name, (np.inf,))[0]:
                    best[key][name] = (kf, tol, q)
    for key, label in (("both", "both walks' mean IoU"), ("worse", "each walk's mean IoU")):
        for name in names:
            got = best.get(key, {}).get(name)
            print(
                f"fewest keyframes at {label} >= {IOU_FLOOR:.2f}, {name:7s}: "
                + (
                    f"{got[0]:.2f} per 100 frames (tolerance {got[1]:g} px, IoU {got[2]:.3f})"
                    if got
                    else "none of these tolerances"
                )
            )


#: The columns of ``--rows``: what identifies a run, then its figures.
ROW_COLUMNS = (
    "trouble",
    "seed",
    "config",
    "tolerance",
    "lay",
    "frames",
    "keyframes",
    "moved",
    "keys",
    "decisions",
    "placed",
    "pointing",
    "watched_s",
    "seconds_per_frame",
    "seconds_per_frame_skilled",
    "mean_error_px",
    "p95_error_px",
    "mean_iou",
    "p5_iou",
)


def write_rows(path: Path, rows: list[dict]) -> None:
    """The runs as CSV (``ROW_COLUMNS``), written whole to a temporary file, then renamed."""
    import csv
    import os

    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        out = csv.DictWriter(fh, ROW_COLUMNS, extrasaction="ignore")
        out.writeheader()
        out.writerows(rows)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _habit(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` of a :class:`Habits` field, the value converted to the field's type."""
    import dataclasses

    name, eq, value = text.partition("=")
    kinds = {f.name: f.type for f in dataclasses.fields(Habits)}
    if not eq or name not in kinds or name == "seed":
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected NAME=VALUE, NAME one of {', '.join(sorted(set(kinds) - {'seed'}))}"
        )
    kind = kinds[name]
    try:
        if kind in ("bool", bool):
            if value.lower() not in ("0", "1", "true", "false"):
                raise ValueError(value)
            return name, value.lower() in ("1", "true")
        return name, (int if kind in ("int", int) else float)(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a {kind}") from None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--tiny", action="store_true", help="1 s, 320x180, one seed (for tests)")
    ap.add_argument("--real", action="store_true", help="the real walks against bench/truth")
    ap.add_argument(
        "--truth",
        type=Path,
        default=TRUTH,
        metavar="DIR",
        help="with --real: the truth to judge against, as bench/walk_truth.py --out DIR "
        "wrote it (default bench/truth)",
    )
    ap.add_argument(
        "--tolerance",
        type=float,
        nargs="+",
        default=[Habits.tolerance_px],
        help="px of drift that makes the annotator correct a frame (with --real; default 10): "
        "fewer keyframes for a lower IoU; several: each run, then the operating points",
    )
    ap.add_argument(
        "--lay",
        type=int,
        default=0,
        metavar="N",
        help="the annotator leaves at least N points on each keyframe's line (default 0: "
        "mends only what drifted)",
    )
    ap.add_argument(
        "--habit",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        type=_habit,
        help="another habit of the annotator than the default (a field of "
        "tuilabel.synth.annotator.Habits, e.g. fine_px=0 or review_speed=1); repeatable",
    )
    ap.add_argument(
        "--walks", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/walks"
    )
    for option, names, what in (
        ("--trackers", CONFIGS, "the tracker configurations to run"),
        ("--troubles", TROUBLES, "the synthetic walks to render"),
    ):
        ap.add_argument(
            option, nargs="+", choices=list(names), default=list(names), help=f"{what} (all)"
        )
    ap.add_argument(
        "--rows",
        type=Path,
        metavar="CSV",
        help="also write every run (walk, seed, tracker, tolerance) as a row of this CSV, "
        "for bench/paired.py",
    )
    args = ap.parse_args()
    configs = {name: cfg for name, cfg in CONFIGS.items() if name in args.trackers}
    habits = dict(args.habit)
    if args.real:
        by_tolerance = {}
        for tol in args.tolerance:
            if len(args.tolerance) > 1:
                print(f"\nannotator's tolerance {tol:g} px")
            by_tolerance[tol] = run_real(
                args.walks, args.seeds, tol, args.lay, configs, habits, args.truth
            )
            summarise(by_tolerance[tol], target=5.0)  # issue 9: >= 5x fewer than the thesis
            time_table(by_tolerance[tol])
        if len(by_tolerance) > 1:
            operating_points(by_tolerance)
        rows = [r for tol_rows in by_tolerance.values() for r in tol_rows]
    else:
        size = tuple(int(v) for v in args.size.split("x"))
        if args.tiny:
            args.seconds, args.seeds, size = 1.0, [0], (320, 180)
        rows = run(args.seconds, args.seeds, size, args.lay, configs, args.troubles, habits)
        summarise(rows)
        time_table(rows)
    if args.rows is not None:
        write_rows(args.rows, rows)
        print(f"wrote {len(rows)} rows to {args.rows}")


if __name__ == "__main__":
    main()
