"""Trail-walk rendering speed (frames/s), rendering alone and with encoding to mp4.

    python bench/synth.py [--frames 150] [--size 1280x720]

Target: rendering >= 30 frames/s at 1280x720.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tuilabel.synth import TrailWalk, WalkSpec, write_walk  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--size", default="1280x720")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    for flags in ({}, {"curves": True, "glare": True, "blur": True, "obstacles": True}):
        spec = WalkSpec(seconds=args.frames / 30, size_wh=(w, h), seed=1, **flags)
        t = time.perf_counter()
        walk = TrailWalk(spec)
        setup = time.perf_counter() - t
        t = time.perf_counter()
        for k in range(spec.n_frames):
            walk.frame(k)
        render = spec.n_frames / (time.perf_counter() - t)
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            write_walk(spec, tmp)
            total = spec.n_frames / (time.perf_counter() - t)
        name = "+".join(flags) or "plain"
        print(
            f"{w}x{h} {name}: setup {setup:.1f} s; rendering {render:.1f} frames/s "
            f"(target >= 30); with mp4 encoding and truth {total:.1f} frames/s"
        )


if __name__ == "__main__":
    main()
