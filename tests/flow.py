"""Reading optical-flow ground truth (Middlebury .flo, TartanAir .npy)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def read_flo(path: Path) -> np.ndarray:
    """A Middlebury .flo file as an (H, W, 2) float32 array; unknown flow becomes NaN."""
    with open(path, "rb") as fh:
        magic = np.fromfile(fh, np.float32, 1)[0]
        assert magic == np.float32(202021.25), f"{path}: not a .flo file"
        w, h = (int(v) for v in np.fromfile(fh, np.int32, 2))
        flow = np.fromfile(fh, np.float32, w * h * 2).reshape(h, w, 2)
    flow = flow.copy()
    flow[np.abs(flow) > 1e9] = np.nan
    return flow


def sample(flow: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """Ground-truth flow at integer-rounded points (the points are placed on pixels)."""
    ix = np.rint(points_xy).astype(int)
    return flow[ix[:, 1], ix[:, 0]]


def opencv_lk(a, b, pts, cfg):
    """OpenCV's own full-frame pyramidal LK with ``cfg``'s window, levels and criteria: the
    reference the tiled LK is compared with. Returns (next_xy, status)."""
    nxt, st, _ = cv2.calcOpticalFlowPyrLK(
        a,
        b,
        pts.astype(np.float32).reshape(-1, 1, 2),
        None,
        winSize=(cfg.win_size, cfg.win_size),
        maxLevel=cfg.max_level,
        criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, cfg.max_iter, cfg.epsilon),
    )
    return nxt.reshape(-1, 2).astype(float), st.reshape(-1).astype(bool)
