"""Writing a rendered walk: the video, its truth file and its camera track."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2

from ..core.errors import TuilabelError
from ..core.labels import FrameLabel, Labels, PathLabel, atomic_write_text, format_labels
from .walk import TrailWalk, WalkSpec

#: The codec of the videos we write: MPEG-4 Part 2 ("mp4v"), which every OpenCV build
#: (opencv-python-headless included) both writes and reads; H.264 encoders are not bundled.
FOURCC = "mp4v"
#: Default bit rate (bits/s): about a phone's for 720p; the encoder's own default is ~36 Mbit/s.
DEFAULT_BITRATE = 12_000_000
CAMERA_COLUMNS = "frame,time_s,x_m,height_m,z_m,yaw_deg,pitch_deg,roll_deg,glare,blur_px"


@dataclass(frozen=True)
class WalkFiles:
    video: Path
    truth: Path
    camera: Path


def walk_files(out_dir: Path, name: str) -> WalkFiles:
    return WalkFiles(
        out_dir / f"{name}.mp4", out_dir / f"{name}.truth.csv", out_dir / f"{name}.camera.csv"
    )


def truth_labels(walk: TrailWalk) -> Labels:
    """The truth of every frame in label-file form (source ``truth``)."""
    labels = Labels()
    for k in range(walk.spec.n_frames):
        line = walk.truth_line(k)
        if line is not None:
            labels.set(k, FrameLabel((PathLabel.from_xy(line, source="truth"),)))
    return labels


def camera_csv(walk: TrailWalk) -> str:
    rows = [CAMERA_COLUMNS]
    for k in range(walk.spec.n_frames):
        p = walk.pose(k)
        rows.append(
            f"{k},{k / walk.spec.fps:.4f},{p.x:.4f},{p.height:.4f},{p.z:.4f},"
            f"{math.degrees(p.yaw):.4f},{math.degrees(p.pitch):.4f},{math.degrees(p.roll):.4f},"
            f"{walk.glare_strength[k]:.3f},{walk.blur_length[k]:.2f}"
        )
    return "\n".join(rows) + "\n"


def write_walk(
    spec: WalkSpec,
    out_dir: str | Path,
    name: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    bitrate: int = DEFAULT_BITRATE,
) -> WalkFiles:
    """Render ``spec`` into ``out_dir``: ``NAME.mp4``, ``NAME.truth.csv``, ``NAME.camera.csv``.

    The video is written to a temporary name and renamed when complete.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = name or f"walk-{spec.seed}"
    files = walk_files(out, name)
    walk = TrailWalk(spec)
    tmp = files.video.with_name(f".{files.video.stem}.partial.mp4")
    params = []
    if bitrate and hasattr(cv2, "VIDEOWRITER_PROP_BITRATE"):
        params = [cv2.VIDEOWRITER_PROP_BITRATE, int(bitrate)]
    writer = cv2.VideoWriter(
        str(tmp), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*FOURCC), spec.fps, spec.size_wh, params
    )
    if not writer.isOpened():
        raise TuilabelError(f"{tmp}: OpenCV cannot write {FOURCC} video here")
    try:
        for k in range(spec.n_frames):
            writer.write(walk.frame(k))
            if progress is not None:
                progress(k + 1, spec.n_frames)
    finally:
        writer.release()
    tmp.replace(files.video)
    atomic_write_text(files.truth, format_labels(truth_labels(walk)))
    atomic_write_text(files.camera, camera_csv(walk))
    return files
