"""Writing a rendered walk: the video, its truth file and its camera track."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..core.labels import FrameLabel, Labels, PathLabel, atomic_write_text, format_labels
from ..core.videowriter import VideoOut
from .walk import TrailWalk, WalkSpec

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
        if line is None:
            continue
        paths = [PathLabel.from_xy(line, source="truth")]
        branch = walk.branch_line(k)  # a fork walk: the branch as path 1 where in view
        if branch is not None:
            paths.append(PathLabel.from_xy(branch, source="truth"))
        labels.set(k, FrameLabel(tuple(paths)))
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
    with VideoOut(files.video, spec.fps, spec.size_wh, bitrate) as video:
        for k in range(spec.n_frames):
            video.write(walk.frame(k))
            if progress is not None:
                progress(k + 1, spec.n_frames)
    atomic_write_text(files.truth, format_labels(truth_labels(walk)))
    atomic_write_text(files.camera, camera_csv(walk))
    return files
