"""Two readings of the real walks' truth side by side, for a person to choose between.

    python bench/truth_compare.py OTHER [--base bench/truth] [--walks ../shared/data/walks]
                                  [--out DIR] [--frames 12]

``OTHER`` and ``--base`` are folders as ``bench/walk_truth.py --out`` writes them (for one,
``--edges boundary --out OTHER``). For each walk this prints how far apart the two readings'
edges and centre lines are, frame by frame (the median over the rows both have), and the
frames where they are furthest apart; with ``--out DIR`` it writes
``DIR/<walk>.compare.png``: those frames' lower halves at twice their size, the base's edges
and centre line in cyan, the other's in magenta, each tile named by its frame and the two
edges' differences (other minus base, source px).

Which reading is the path's edge is a judgement of the image (a kerb strip, a shaded border):
the sheet is what a person decides it by, and what the figures of ``bench/effort.py
--truth`` then follow.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from walk_truth import read_centre  # noqa: E402

from tuilabel.core.frames import open_frames  # noqa: E402

WALKS = ("path-walk-a", "path-walk-b")
BASE_COLOUR = (255, 255, 0)  # BGR: cyan
OTHER_COLOUR = (255, 0, 255)  # magenta
ZOOM = 2


def differences(base: np.ndarray, other: np.ndarray) -> np.ndarray | None:
    """Other minus base on the rows both readings have (matched to a tenth of a pixel): the
    median of the left edge's, the right edge's and the centre line's differences; None
    when they share no row."""
    b = {round(float(y), 1): row for y, *row in base.tolist()}
    o = {round(float(y), 1): row for y, *row in other.tolist()}
    common = sorted(set(b) & set(o))
    if not common:
        return None
    d = np.array([[o[y][k] - b[y][k] for k in (1, 2, 0)] for y in common])  # left, right, x
    return np.median(d, axis=0)


def furthest_apart(diffs: dict[int, np.ndarray], n: int, spacing: int = 5) -> list[int]:
    """The ``n`` frames whose edges differ most (the larger of the two edges' median
    differences), no two within ``spacing`` frames of each other (neighbouring frames look
    alike), in frame order."""
    order = sorted(diffs, key=lambda f: -float(np.max(np.abs(diffs[f][:2]))))
    picked: list[int] = []
    for f in order:
        if len(picked) == n:
            break
        if all(abs(f - g) >= spacing for g in picked):
            picked.append(f)
    return sorted(picked)


def _draw(img: np.ndarray, rows: np.ndarray, colour, top: int) -> None:
    """A reading's edges and centre line on ``img`` (the frame from row ``top`` down, at
    ZOOM times its size)."""
    for k in (1, 2, 3):  # x, left, right
        pts = np.stack([rows[:, k], rows[:, 0] - top], axis=1) * ZOOM
        cv2.polylines(img, [pts.round().astype(np.int32)], False, colour, 1, cv2.LINE_AA)


def sheet(
    read: Callable[[int], np.ndarray],
    base: dict[int, np.ndarray],
    other: dict[int, np.ndarray],
    frames: list[int],
    cols: int = 2,
) -> np.ndarray:
    """The lower half of each of ``frames`` (``read(f)``: the BGR frame) at ZOOM times its
    size, both readings drawn on it, tiled ``cols`` to a row."""
    tiles = []
    for f in frames:
        img = read(f)
        h, w = img.shape[:2]
        top = h // 2
        tile = cv2.resize(img[top:], (w * ZOOM, (h - top) * ZOOM), interpolation=cv2.INTER_CUBIC)
        _draw(tile, base[f], BASE_COLOUR, top)
        _draw(tile, other[f], OTHER_COLOUR, top)
        d = differences(base[f], other[f])
        text = f"{f}  left {d[0]:+.1f}  right {d[1]:+.1f} px" if d is not None else f"{f}"
        for colour, thick in (((0, 0, 0), 5), ((255, 255, 255), 2)):
            cv2.putText(tile, text, (12, 40), cv2.FONT_HERSHEY_SIMPLEX, 1.1, colour, thick)
        tiles.append(tile)
    if not tiles:
        return np.zeros((1, 1, 3), np.uint8)
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    return np.vstack([np.hstack(tiles[i : i + cols]) for i in range(0, len(tiles), cols)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("other", type=Path, help="the other reading's folder")
    ap.add_argument("--base", type=Path, default=HERE / "truth", help="default bench/truth")
    ap.add_argument("--walks", type=Path, default=HERE.parents[1] / "shared" / "data" / "walks")
    ap.add_argument("--out", type=Path, help="write <walk>.compare.png into this folder")
    ap.add_argument("--frames", type=int, default=12, help="frames on each sheet (12)")
    args = ap.parse_args()
    for name in WALKS:
        base = read_centre(args.base / f"{name}.centre.csv")
        other = read_centre(args.other / f"{name}.centre.csv")
        diffs = {f: d for f in sorted(set(base) & set(other))
                 if (d := differences(base[f], other[f])) is not None}  # fmt: skip
        if not diffs:
            print(f"{name}: no frame in both readings")
            continue
        d = np.array(list(diffs.values()))
        apart = np.max(np.abs(d[:, :2]), axis=1)
        print(
            f"{name}: {len(diffs)} frames in both; other minus base, median over frames: "
            f"left {np.median(d[:, 0]):+.1f}, right {np.median(d[:, 1]):+.1f}, centre "
            f"{np.median(d[:, 2]):+.1f} px; an edge over 3 px apart in "
            f"{np.mean(apart > 3):.0%} of frames, over 8 px in {np.mean(apart > 8):.0%}"
        )
        picked = furthest_apart(diffs, args.frames)
        print("  furthest apart: " + ", ".join(
            f"{f} ({diffs[f][0]:+.1f}/{diffs[f][1]:+.1f})" for f in picked))  # fmt: skip
        if args.out:
            with open_frames(args.walks / f"{name}.mp4") as src:
                img = sheet(src.read, base, other, picked)
            args.out.mkdir(parents=True, exist_ok=True)
            path = args.out / f"{name}.compare.png"
            cv2.imwrite(str(path), img)
            print(f"  wrote {path}")


if __name__ == "__main__":
    main()
