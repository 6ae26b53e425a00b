"""The adjudication benchmark runs on a tiny configuration (figures printed, not timed)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench" / "adjudicate.py"


def test_adjudication_benchmark_tiny_run_prints_its_tables():
    out = subprocess.run(
        [sys.executable, str(BENCH), "--tiny", "--troubles", "plain", "troubles"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split()[:2] == ["walk", "seed"]
    runs = [ln.split() for ln in lines[1:3]]
    assert [r[0] for r in runs] == ["plain", "troubles"]
    for r in runs:
        iou_a, iou_b, consensus = (float(v) for v in r[2:5])
        by_hand, auto = int(r[5]), int(r[6])
        assert 0 < min(iou_a, iou_b, consensus) <= 1
        assert by_hand + auto == 30  # 1 s at 30 fps: every frame decided, one way or the other
        spf = float(r[8])
        # A frame decided by hand costs at least its M (1.35 s) and its choice key (0.28 s).
        assert spf >= by_hand * (1.35 + 0.28) / 30 - 1e-3
    summary = next(ln for ln in lines if ln.startswith("all "))
    assert len(summary.split()) == 8
    assert "frames decided by hand" in out.stdout
