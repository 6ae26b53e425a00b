"""Export formats' time against ``--format masks`` on the sample clip, measured in one run.

    python bench/export.py [--rounds 3]

Each round exports ``sample_data/trail.mp4`` with Alice's labels in every format into a fresh
folder (in turn, so all see the same machine load), through the same code as
``tuilabel export``; prints seconds per format and the ratio to masks. Target: every format
within 1.5x of masks (they share the decode; cvat decodes nothing).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tuilabel.tools.export import FORMATS, plan, run_export  # noqa: E402

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    times: dict[str, list[float]] = {f: [] for f in FORMATS}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for fmt in FORMATS:
                out = Path(tmp) / f"{fmt}-{r}"
                jobs = plan(
                    SAMPLE / "trail.mp4", SAMPLE / "trail.alice.labels.csv", out, None, "jpg",
                    fmt=fmt,
                )  # fmt: skip
                t = time.perf_counter()
                run_export(jobs, workers=1)
                times[fmt].append(time.perf_counter() - t)
    base = statistics.median(times["masks"])
    for fmt, ts in times.items():
        med = statistics.median(ts)
        print(
            f"{fmt:6s} {med:6.2f} s (rounds: {', '.join(f'{t:.2f}' for t in ts)})  "
            f"{med / base:4.2f}x masks (target <= 1.5)"
        )


if __name__ == "__main__":
    main()
