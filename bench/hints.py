"""Frame hints: speed against decode-only, and the flags against truth.

    python bench/hints.py [--seeds 4 5 6 7] [--walks ../shared/data/walks] [--sheet DIR]

1. Speed: on a 10 s 1280x720 rendered walk, :func:`tuilabel.core.hints.video_hints`
   (decode included) against decode-only, alternating, 3 rounds. Target: >= 200 frames/s.
2. Truth: rendered walks with glare and motion blur (``tuilabel synth --glare --blur``; seeds
   other than the ones the thresholds were chosen on, 0-3), precision and recall of the
   ``motion_blur`` flag against frames whose generated blur is at least ``BLUR_SEEN`` px long
   and of ``glare`` against frames whose generated glare strength is at least ``GLARE_SEEN``.
3. Real walks: flags per 100 frames (they show no glare and little blur to the eye: every
   flag there is looked at, ``--sheet`` draws the flagged frames).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tuilabel.core import hints as H  # noqa: E402
from tuilabel.core.frames import open_frames  # noqa: E402
from tuilabel.synth import WalkSpec, write_walk  # noqa: E402

BLUR_SEEN = 5.0  # px of blur (at 1280 wide) a person sees
GLARE_SEEN = 0.5  # generated glare strength (0..1) a person sees


def speed(tmp: Path) -> None:
    files = write_walk(WalkSpec(seconds=10, size_wh=(1280, 720), seed=11), tmp, "speed")
    dec, hin = [], []
    for _ in range(3):
        with open_frames(files.video, cache_bytes=0) as src:
            t = time.perf_counter()
            for f in range(src.info.frame_count):
                src.read(f)
            dec.append(src.info.frame_count / (time.perf_counter() - t))
        with open_frames(files.video, cache_bytes=0) as src:
            t = time.perf_counter()
            n = len(H.video_hints(src))
            hin.append(n / (time.perf_counter() - t))
    print(
        f"speed (1280x720, decode included): hints {statistics.median(hin):.0f} frames/s, "
        f"decode-only {statistics.median(dec):.0f} frames/s (target >= 200)"
    )


def truth(tmp: Path, seeds: list[int]) -> None:
    tp = {k: 0 for k in ("motion_blur", "glare")}
    fp, fn = dict(tp), dict(tp)
    for seed in seeds:
        spec = WalkSpec(seconds=10, size_wh=(1280, 720), seed=seed, glare=True, blur=True)
        files = write_walk(spec, tmp, f"t{seed}")
        with open(files.camera, newline="") as fh:
            cam = {int(r["frame"]): r for r in csv.DictReader(fh)}
        with open_frames(files.video) as src:
            hs = H.video_hints(src)
        for h in hs:
            seen = {
                "motion_blur": float(cam[h.frame]["blur_px"]) >= BLUR_SEEN,
                "glare": float(cam[h.frame]["glare"]) >= GLARE_SEEN,
            }
            for k, s in seen.items():
                flagged = k in h.flags
                tp[k] += flagged and s
                fp[k] += flagged and not s
                fn[k] += s and not flagged
    print(f"truth (seeds {' '.join(map(str, seeds))}, 10 s each):")
    for k in tp:
        p = tp[k] / max(tp[k] + fp[k], 1)
        r = tp[k] / max(tp[k] + fn[k], 1)
        print(f"  {k:12s} precision {p:.3f} recall {r:.3f} (tp {tp[k]}, fp {fp[k]}, fn {fn[k]})")


def real(walks: Path, sheet: Path | None) -> None:
    for name in ("path-walk-a", "path-walk-b"):
        video = walks / f"{name}.mp4"
        if not video.exists():
            print(f"{name}: not found, skipped")
            continue
        with open_frames(video) as src:
            hs = H.video_hints(src)
            n = len(hs)
            counts = {k: sum(1 for h in hs if k in h.flags) for k in H.FLAGS}
            print(
                f"{name}: flags per 100 frames: "
                + ", ".join(f"{k} {100 * v / n:.1f}" for k, v in counts.items())
                + f"; suggested issues: {', '.join(H.suggested_issues(hs)) or 'none'}"
            )
            flagged = [h for h in hs if h.flags]
            if sheet is not None and flagged:
                tiles = []
                for h in flagged[:40]:
                    img = cv2.resize(src.read(h.frame), (424, 240))
                    text = f"{h.frame} {' '.join(h.flags)}"
                    cv2.putText(img, text, (6, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 4)
                    cv2.putText(img, text, (6, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255,) * 3, 1)
                    tiles.append(img)
                while len(tiles) % 5:
                    tiles.append(np.zeros_like(tiles[0]))
                rows = [np.hstack(tiles[i : i + 5]) for i in range(0, len(tiles), 5)]
                sheet.mkdir(parents=True, exist_ok=True)
                cv2.imwrite(str(sheet / f"{name}.flags.png"), np.vstack(rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[4, 5, 6, 7])
    ap.add_argument(
        "--walks", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/walks"
    )
    ap.add_argument("--sheet", type=Path, help="contact sheets of the real walks' flagged frames")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        speed(Path(tmp))
        truth(Path(tmp), args.seeds)
    real(args.walks, args.sheet)


if __name__ == "__main__":
    main()
