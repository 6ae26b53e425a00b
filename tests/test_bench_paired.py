"""bench/paired.py: two code states' simulated-annotator runs compared seed by seed."""

from __future__ import annotations

import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


paired = _load("paired")

COLUMNS = ("trouble", "seed", "config", "tolerance", "lay", "frames", "keyframes", "mean_iou")


def _write(path: Path, runs: list[tuple]) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        w.writerows(runs)
    return path


def _run_paired(before: Path, after: Path) -> subprocess.CompletedProcess:
    """``bench/paired.py BEFORE AFTER`` as a person runs it."""
    return subprocess.run(
        [sys.executable, str(BENCH / "paired.py"), str(before), str(after)],
        capture_output=True,
        text=True,
        timeout=60,
    )


def _runs(kf: list[int], frames: list[int], iou: list[float]) -> list[dict]:
    return [
        dict(frames=f, keyframes=k, mean_iou=q) for k, f, q in zip(kf, frames, iou, strict=True)
    ]


def test_pooled_difference_and_its_interval_worked_by_hand():
    """Two runs of 100 and 300 frames: 1 and 3 keyframes before, 2 and 9 after. Pooled:
    4/400 -> 11/400, i.e. 1.00 -> 2.75 per 100 frames. A resample is run 0 twice (2 more
    keyframes in 200 frames: +1.0), run 1 twice (12 in 600: +2.0) or one of each (7 in 400:
    +1.75), with chances 1/4, 1/4, 1/2: the 95% interval is [+1.0, +2.0] exactly."""
    p = paired.compare(
        _runs([1, 3], [100, 300], [0.9, 0.8]), _runs([2, 9], [100, 300], [0.95, 0.8])
    )
    assert p.runs == 2
    assert p.kf_before == pytest.approx(1.0) and p.kf_after == pytest.approx(2.75)
    assert p.kf_diff == pytest.approx(1.75)
    assert p.kf_ci == pytest.approx((1.0, 2.0))
    assert (p.worse, p.better) == (2, 0)
    assert p.iou_diff == pytest.approx(0.025)
    assert p.iou_ci == pytest.approx((0.0, 0.05))


def test_interval_matches_the_normal_approximation_on_many_runs():
    """Independent check: on 400 runs of equal length the pooled difference is the mean of
    the per-run differences, and its bootstrap interval is close to mean +- 1.96 s/sqrt(n)."""
    rng = np.random.default_rng(7)
    n = 400
    before = rng.poisson(9, n)
    after = before + rng.integers(-3, 5, n)  # differences uniform on -3..4: mean 0.5
    p = paired.compare(
        _runs(before.tolist(), [100] * n, [0.9] * n), _runs(after.tolist(), [100] * n, [0.9] * n)
    )
    d = (after - before).astype(float)
    half = 1.96 * d.std(ddof=1) / np.sqrt(n)
    assert p.kf_diff == pytest.approx(d.mean())
    assert p.kf_ci[0] == pytest.approx(d.mean() - half, abs=0.1 * half)
    assert p.kf_ci[1] == pytest.approx(d.mean() + half, abs=0.1 * half)
    assert p.worse == int((d > 0).sum()) and p.better == int((d < 0).sum())


def test_command_pairs_runs_and_pools_the_real_walks(tmp_path):
    before = _write(
        tmp_path / "before.csv",
        [
            ("path-walk-a", 0, "ours", 10.0, 0, 100, 3, 0.95),
            ("path-walk-b", 0, "ours", 10.0, 0, 100, 2, 0.94),
            ("path-walk-a", 1, "ours", 10.0, 0, 100, 4, 0.93),
            ("path-walk-a", 2, "ours", 10.0, 0, 100, 4, 0.93),  # no match after
        ],
    )
    after = _write(
        tmp_path / "after.csv",
        [
            ("path-walk-b", 0, "ours", 10.0, 0, 100, 1, 0.95),
            ("path-walk-a", 0, "ours", 10.0, 0, 100, 3, 0.95),
            ("path-walk-a", 1, "ours", 10.0, 0, 100, 2, 0.94),
        ],
    )
    out = _run_paired(before, after)
    assert out.returncode == 0, out.stderr
    # walks (12 columns), then: tracker, tol, lay, runs, kf/100 before, after, diff, ...
    rows = {
        ln[:12].strip(): ln[12:].split()[:7]
        for ln in out.stdout.splitlines()[1:]
        if ln.startswith(("path-walk", "both walks"))
    }
    # walk a: 7 -> 5 keyframes in 200 frames; both walks: 9 -> 6 in 300
    assert rows["path-walk-a"] == ["ours", "10", "0", "2", "3.50", "2.50", "-1.00"]
    assert rows["path-walk-b"] == ["ours", "10", "0", "1", "2.00", "1.00", "-1.00"]
    assert rows["both walks"] == ["ours", "10", "0", "3", "3.00", "2.00", "-1.00"]
    assert "1 run(s) in only one of the files, left out" in out.stdout


@pytest.mark.parametrize(
    "runs, expected",
    [
        ([("plain", 0, "ours", 10, 0, 100, "many", 0.9)], "line 2: keyframes = 'many'"),
        ([("plain", 0, "ours", 10, 0, 0, 1, 0.9)], "line 2: frames = 0, expected > 0"),
        (
            [("plain", 0, "ours", 10, 0, 100, 1, 0.9), ("plain", 0, "ours", 10, 0, 100, 2, 0.9)],
            "line 3: a second run of plain, 0, ours, 10, 0",
        ),
    ],
)
def test_bad_rows_are_named_in_one_line(tmp_path, runs, expected):
    bad = _write(tmp_path / "bad.csv", runs)
    good = _write(tmp_path / "good.csv", [("plain", 0, "ours", 10, 0, 100, 1, 0.9)])
    out = _run_paired(good, bad)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and str(bad) in out.stderr and expected in out.stderr


def test_a_file_without_the_columns_is_refused(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("walk,seed,keyframes\na,0,1\n")
    with pytest.raises(paired.RowsError, match=r"bad\.csv: no column trouble, config"):
        paired.read_rows(bad)


def test_effort_rows_are_read_back_and_match_its_table(tmp_path):
    """What bench/effort.py --rows writes, bench/paired.py reads, with the figures the
    table printed."""
    rows = tmp_path / "rows.csv"
    out = subprocess.run(
        [
            sys.executable,
            str(BENCH / "effort.py"),
            "--tiny",
            "--trackers",
            "ours",
            "--troubles",
            "plain",
            "--rows",
            str(rows),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    runs = paired.read_rows(rows)
    assert list(runs) == [("plain", "0", "ours", "10.0", "0")]
    (run,) = runs.values()
    table = next(ln.split() for ln in out.stdout.splitlines() if ln.startswith("plain     ours "))
    assert float(table[2]) == pytest.approx(100 * run["keyframes"] / run["frames"], abs=0.005)
    assert float(table[7]) == pytest.approx(run["mean_iou"], abs=0.0005)
    # The time table: seconds per frame as the rows carry it, and its parts add up.
    time = next(ln.split() for ln in out.stdout.splitlines() if ln.startswith("plain       ours "))
    keys_s, mental_s, point_s, watch_s, per_frame = map(float, (time[3], time[5], *time[6:9]))
    assert per_frame == pytest.approx(run["seconds_per_frame"], abs=0.0005)
    assert (keys_s + mental_s + point_s + watch_s) / 100 == pytest.approx(per_frame, abs=0.001)
    assert not list(tmp_path.glob("*.tmp"))


def test_seconds_per_frame_pooled_over_the_frames_worked_by_hand():
    """Runs of 100 and 300 frames at 0.30 and 0.20 s a frame before (90 s in 400 frames:
    0.225), 0.10 and 0.10 after (0.100): -0.125. A resample is run 0 twice (-0.20), run 1
    twice (-0.10) or one of each (-0.125): the interval is [-0.20, -0.10]. Rows without
    the figure (older files) compare as before, without it."""
    before = _runs([1, 3], [100, 300], [0.9, 0.8])
    after = _runs([2, 9], [100, 300], [0.95, 0.8])
    assert paired.compare(before, after).spf is None
    for runs, spf in ((before, (0.3, 0.2)), (after, (0.1, 0.1))):
        for r, s in zip(runs, spf, strict=True):
            r["seconds_per_frame"] = s
    b, a, ci = paired.compare(before, after).spf
    assert b == pytest.approx(0.225) and a == pytest.approx(0.1)
    assert ci == pytest.approx((-0.2, -0.1))


def test_rows_files_with_and_without_the_time_column_pair(tmp_path):
    old = _write(tmp_path / "old.csv", [("plain", 0, "ours", 10, 0, 100, 2, 0.9)])
    new = tmp_path / "new.csv"
    with open(new, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow((*COLUMNS, "seconds_per_frame"))
        w.writerow(("plain", 0, "ours", 10, 0, 100, 1, 0.92, 0.2))
    assert paired.read_rows(new)[("plain", "0", "ours", "10", "0")]["seconds_per_frame"] == 0.2
    for a, b in ((old, new), (new, new)):
        out = _run_paired(a, b)
        assert out.returncode == 0, out.stderr
        assert ("s/frame 0.200 -> 0.200" in out.stdout) == (a == new)
