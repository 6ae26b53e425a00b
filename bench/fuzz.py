"""A longer fuzz of the readers than the test suite runs (tests/test_properties.py).

    python bench/fuzz.py [--examples 2000]

Runs every property of tests/test_properties.py with ``--examples`` examples each (the suite
runs 60) and prints, per property, the examples run and the seconds taken. Exit status 1 when
a property fails (hypothesis prints the smallest failing input).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--examples", type=int, default=2000)
    args = ap.parse_args()
    env = {**os.environ, "TUILABEL_FUZZ_EXAMPLES": str(args.examples)}
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--durations=0",
         "tests/test_properties.py"],
        cwd=ROOT, env=env, capture_output=True, text=True,
    )  # fmt: skip
    print(f"examples per property: {args.examples}")
    for line in out.stdout.splitlines():
        if " call " in line:
            secs, _, name = line.split(maxsplit=2)
            print(f"  {name.split('::')[-1]:<70} {secs}")
    print(out.stdout.strip().splitlines()[-1] if out.stdout.strip() else out.stderr)
    print(f"total {time.perf_counter() - t0:.1f} s")
    if out.returncode:
        print(out.stdout[-6000:])
    return out.returncode


if __name__ == "__main__":
    sys.exit(main())
