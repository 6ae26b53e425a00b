"""The labeling-effort benchmark runs on a tiny configuration (figures printed, not timed)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench" / "effort.py"


def test_effort_benchmark_tiny_run_prints_its_table():
    out = subprocess.run(
        [sys.executable, str(BENCH), "--tiny"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split()[:3] == ["walks", "config", "keyframes/100"]
    cut = next(i for i, ln in enumerate(lines) if ln.startswith("time (Keystroke-Level Model"))
    times, lines = lines[cut:], lines[:cut]
    # The time table: one row per walk and tracker, seconds per frame > 0.
    assert len([ln for ln in times if ln.split()[:1] in (["plain"], ["troubles"])]) == 6
    rows = [
        ln.split()
        for ln in lines
        if ln.split()[:1] in (["plain"], ["troubles"])
        and ln.split()[1] in ("thesis", "points", "ours")
    ]
    assert len(rows) == 6
    for r in rows:
        keyframes, iou = float(r[2]), float(r[7])
        assert keyframes > 0 and 0 < iou <= 1
    assert any("keyframes thesis / ours" in ln for ln in lines)


def _load_bench():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_effort", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_operating_points_pick_the_fewest_keyframes_that_keep_the_iou(capsys):
    """Worked by hand: two walks of 100 frames, three trackers, two tolerances. 'ours' at 20
    px has fewer keyframes (3 of 200: 1.5 per 100) at a mean IoU of 0.91, but walk a alone
    is at 0.89: it is the pick for both walks' IoU, not for each walk's (there 10 px, 2.5)."""
    bench = _load_bench()

    # tolerance -> tracker -> (walk a keyframes, IoU, walk b keyframes, IoU), 100 frames each
    table = {
        10.0: {
            "ours": (2, 0.95, 3, 0.93),
            "points": (40, 0.92, 50, 0.90),
            "thesis": (60, 0.91, 70, 0.87),
        },
        20.0: {
            "ours": (1, 0.89, 2, 0.93),
            "points": (30, 0.88, 30, 0.88),
            "thesis": (50, 0.90, 50, 0.89),
        },
    }
    by_tol = {
        tol: [
            dict(trouble=w, config=c, frames=100, keyframes=k, mean_iou=q)
            for c, (ka, qa, kb, qb) in per.items()
            for w, k, q in (("a", ka, qa), ("b", kb, qb))
        ]
        for tol, per in table.items()
    }
    bench.operating_points(by_tol)
    out = capsys.readouterr().out
    picks = {
        ln.split(":")[0]: ln.split(":", 1)[1].strip()
        for ln in out.splitlines()
        if ln.startswith("fewest")
    }
    assert picks["fewest keyframes at both walks' mean IoU >= 0.90, ours   "].startswith(
        "1.50 per 100 frames (tolerance 20 px, IoU 0.910)"
    )
    assert picks["fewest keyframes at each walk's mean IoU >= 0.90, ours   "].startswith(
        "2.50 per 100 frames (tolerance 10 px, IoU 0.930)"
    )
    assert picks["fewest keyframes at both walks' mean IoU >= 0.90, points "].startswith("45.00")
    # thesis: 0.895 at 20 px (both) misses; at 10 px both walks' mean is 0.89: none at all
    assert picks["fewest keyframes at both walks' mean IoU >= 0.90, thesis "] == (
        "none of these tolerances"
    )


def test_habit_option_takes_a_habits_field_in_its_own_type_and_names_what_is_wrong():
    import argparse

    import pytest

    bench = _load_bench()
    assert bench._habit("fine_px=0") == ("fine_px", 0.0)
    assert bench._habit("track_frames=60") == ("track_frames", 60)
    assert bench._habit("shift_lines=false") == ("shift_lines", False)
    with pytest.raises(argparse.ArgumentTypeError, match="'fine=1': expected NAME=VALUE"):
        bench._habit("fine=1")
    with pytest.raises(argparse.ArgumentTypeError, match="'abc' is not a"):
        bench._habit("track_frames=abc")
    with pytest.raises(argparse.ArgumentTypeError, match="expected NAME=VALUE"):
        bench._habit("seed=3")  # the seeds are --seeds
