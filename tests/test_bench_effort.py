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
