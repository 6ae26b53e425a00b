"""Review overlays: a video with two annotators' paths, red and blue, overlap in between."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from ..core.errors import TuilabelError
from ..core.frames import open_frames
from ..core.geometry import PathShape, rasterize
from ..core.labels import Labels
from ..core.store import load_labels
from ..core.videowriter import VideoOut

RED = np.array([40, 40, 230], np.float32)  # BGR
BLUE = np.array([230, 90, 30], np.float32)
MIX = np.array([200, 60, 200], np.float32)  # the overlap: a mix of the two


def draw_frame(
    frame: np.ndarray, k: int, shape: PathShape, a: Labels, b: Labels | None
) -> np.ndarray:
    out = frame.astype(np.float32)
    pa = [p.xy for p in a.frames[k].paths if len(p)] if k in a else []
    pb = [p.xy for p in b.frames[k].paths if len(p)] if b is not None and k in b else []
    ma = rasterize(pa, shape) > 0 if pa else np.zeros(frame.shape[:2], bool)
    mb = rasterize(pb, shape) > 0 if pb else np.zeros(frame.shape[:2], bool)
    for mask, colour in ((ma & ~mb, RED), (mb & ~ma, BLUE), (ma & mb, MIX)):
        out[mask] = out[mask] * 0.55 + colour * 0.45
    img = np.clip(out, 0, 255).astype(np.uint8)
    for paths, colour in ((pa, (60, 60, 255)), (pb, (255, 140, 60))):
        for pts in paths:
            q = np.round(pts).astype(np.int32)
            cv2.polylines(img, [q], False, tuple(int(c) for c in colour), 2, cv2.LINE_AA)
            for x, y in q:
                cv2.circle(img, (int(x), int(y)), 4, (255, 255, 255), -1, cv2.LINE_AA)
    union = (ma | mb).sum()
    text = f"frame {k}"
    if b is not None:
        iou = (ma & mb).sum() / union if union else 0.0
        text += f"  IoU {iou:.3f}"
    cv2.putText(img, text, (12, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 0), 4, cv2.LINE_AA)
    cv2.putText(img, text, (12, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2, cv2.LINE_AA)
    return img


def render_overlay(
    video: Path,
    a: Path,
    b: Path | None,
    out: Path | None,
    frames_dir: Path | None,
    width: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> int:
    """Write the overlay video (``out``) or PNG frames (``frames_dir``); returns frames.
    A label file that does not exist is an error (the labeler starts a new file there; a
    reader has nothing to draw)."""
    for p in (a, b):
        if p is not None and not Path(p).exists():
            raise TuilabelError(f"{p}: no such label file")
    with open_frames(video) as src:
        size = src.info.size_wh
        la = load_labels(a, size)[0]
        lb = load_labels(b, size)[0] if b is not None else None
        shape = PathShape.for_size(size, max_width=width)
        n = src.info.frame_count
        if frames_dir is not None:
            frames_dir.mkdir(parents=True, exist_ok=True)
            for k in range(n):
                img = draw_frame(src.read(k), k, shape, la, lb)
                cv2.imwrite(str(frames_dir / f"{k:06d}.png"), img)
                if progress is not None:
                    progress(k + 1, n)
        else:
            assert out is not None
            with VideoOut(out, src.info.fps, size) as video:
                for k in range(n):
                    video.write(draw_frame(src.read(k), k, shape, la, lb))
                    if progress is not None:
                        progress(k + 1, n)
    return n
