"""Frame hints: trouble the frames themselves show — motion blur, glare, bright spots, fast
camera motion — measured in one sequential pass and flagged as the schema's issues.

Per frame, on a copy shrunk to :data:`WORK_WIDTH` pixels wide (grayscale):

* ``sharpness``: variance of the Laplacian (high-frequency energy); judged against the
  video's own running median (:data:`SHARP_WINDOW` frames around it), since a forest in
  shade and a paved path in the sun differ tenfold;
* ``glare``: the share of the frame inside large bright regions (pixels at or above
  :data:`SATURATED` in connected regions of at least :data:`GLARE_REGION` of the frame);
* ``bright_spots``: how many small bright regions (:data:`SPOT_MIN_PX` px up to
  :data:`GLARE_REGION` of the frame) there are;
* ``exposure``: mean brightness, 0..1;
* ``motion_px``: the camera's motion since the previous frame, in source pixels (phase
  correlation of the shrunk frames: the image's dominant shift).

Flags (the schema's issue keys), thresholds stated in the README:

* ``motion_blur``: sharpness below :data:`BLUR_RATIO` of the running median;
* ``glare``: glare share at least :data:`GLARE_SHARE` above its running median (a sky that
  is white all along is the video's exposure, not glare);
* ``bright_spots``: at least :data:`SPOTS` more small bright regions than their running
  median.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .errors import HintsFileError
from .frames import FrameSource

WORK_WIDTH = 320  # px: frames are measured at this width
SATURATED = 250  # gray level counted as saturated
GLARE_REGION = 0.004  # of the frame: a bright region this large is glare, smaller a spot
SPOT_MIN_PX = 3  # px at the working size: smaller bright specks are noise
GLARE_SHARE = 0.02  # of the frame inside glare regions: flagged ``glare``
SPOTS = 6  # small bright regions above their running median: flagged ``bright_spots``
BLUR_RATIO = 0.65  # of the running median sharpness: flagged ``motion_blur``
SHARP_WINDOW = 61  # frames in the running median (centred)

FLAGS = ("motion_blur", "glare", "bright_spots")
COLUMNS = ("frame", "sharpness", "sharpness_ratio", "glare", "bright_spots", "exposure",
           "motion_px", "flags")  # fmt: skip


@dataclass(frozen=True)
class FrameMeasure:
    """One frame's raw measures (before it is judged against the video)."""

    frame: int
    sharpness: float
    glare: float
    bright_spots: int
    exposure: float
    motion_px: float


@dataclass(frozen=True)
class FrameHint:
    """One frame's measures and flags."""

    frame: int
    sharpness: float
    sharpness_ratio: float
    glare: float
    bright_spots: int
    exposure: float
    motion_px: float
    flags: tuple[str, ...]

    def row(self) -> list[str]:
        return [
            str(self.frame),
            f"{self.sharpness:.2f}",
            f"{self.sharpness_ratio:.3f}",
            f"{self.glare:.4f}",
            str(self.bright_spots),
            f"{self.exposure:.3f}",
            "" if np.isnan(self.motion_px) else f"{self.motion_px:.2f}",
            ";".join(self.flags),
        ]


class Measurer:
    """Measures frames in order (keeps the previous one for the motion)."""

    def __init__(self, size_wh: tuple[int, int]) -> None:
        w, h = size_wh
        self.scale = min(1.0, WORK_WIDTH / w)
        self.work = (max(8, round(w * self.scale)), max(8, round(h * self.scale)))
        self.window = cv2.createHanningWindow(self.work, cv2.CV_32F)
        self.prev: np.ndarray | None = None
        self.prev_frame = -2

    def measure(self, frame: int, bgr: np.ndarray) -> FrameMeasure:
        full = bgr if bgr.ndim == 2 else cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        gray = cv2.resize(full, self.work, interpolation=cv2.INTER_AREA)
        sharp = float(cv2.Laplacian(gray, cv2.CV_32F).var())
        bright = (gray >= SATURATED).astype(np.uint8)
        glare, spots = 0.0, 0
        if bright.any():
            n, _, stats, _ = cv2.connectedComponentsWithStats(bright, connectivity=8)
            areas = stats[1:n, cv2.CC_STAT_AREA]
            big = gray.size * GLARE_REGION
            glare = float(areas[areas >= big].sum()) / gray.size
            spots = int(((areas >= SPOT_MIN_PX) & (areas < big)).sum())
        f32 = gray.astype(np.float32)
        motion = float("nan")
        if self.prev is not None and frame == self.prev_frame + 1:
            (dx, dy), _ = cv2.phaseCorrelate(self.prev, f32, self.window)
            motion = float(np.hypot(dx, dy)) / self.scale
        self.prev, self.prev_frame = f32, frame
        return FrameMeasure(frame, sharp, glare, spots, float(gray.mean()) / 255.0, motion)


def measure_frames(
    source: FrameSource,
    progress: Callable[[int, int], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> Iterator[FrameMeasure]:
    """Every frame's measures, in one sequential pass (a frame that fails to decode is left
    out)."""
    from .errors import FrameDecodeError

    m = Measurer(source.info.size_wh)
    n = source.info.frame_count
    for f in range(n):
        if cancel is not None and cancel():
            return
        try:
            bgr = source.read(f)
        except FrameDecodeError:
            continue
        yield m.measure(f, bgr)
        if progress is not None and (f % 50 == 0 or f == n - 1):
            progress(f + 1, n)


def judge(measures: list[FrameMeasure]) -> list[FrameHint]:
    """Flag each frame against its video's own running medians."""
    if not measures:
        return []
    med = _running_median([m.sharpness for m in measures])
    glare_base = _running_median([m.glare for m in measures])
    spots_base = _running_median([m.bright_spots for m in measures])
    out = []
    for m, md, gb, sb in zip(measures, med, glare_base, spots_base, strict=True):
        ratio = m.sharpness / md if md > 0 else 1.0
        flags = []
        if ratio < BLUR_RATIO:
            flags.append("motion_blur")
        # Against the video's own level: a bright sky all along is exposure, not glare.
        if m.glare - gb >= GLARE_SHARE:
            flags.append("glare")
        if m.bright_spots - sb >= SPOTS:
            flags.append("bright_spots")
        out.append(
            FrameHint(
                m.frame,
                m.sharpness,
                float(ratio),
                m.glare,
                m.bright_spots,
                m.exposure,
                m.motion_px,
                tuple(flags),
            )  # fmt: skip
        )
    return out


def _running_median(values) -> np.ndarray:
    v = np.asarray(values, float)
    half = SHARP_WINDOW // 2
    return np.array([np.median(v[max(0, i - half) : i + half + 1]) for i in range(len(v))])


def video_hints(source: FrameSource, progress=None, cancel=None) -> list[FrameHint]:
    """The hints of every frame of ``source``."""
    return judge(list(measure_frames(source, progress, cancel)))


#: What the flags depend on: a hints file written with other thresholds is not reused.
SETTINGS = (WORK_WIDTH, SATURATED, GLARE_REGION, SPOT_MIN_PX, GLARE_SHARE, SPOTS, BLUR_RATIO,
            SHARP_WINDOW)  # fmt: skip


def format_hints(hints: list[FrameHint]) -> str:
    """The hints as CSV (:data:`COLUMNS`), as ``tuilabel hints`` writes them."""
    lines = [",".join(COLUMNS)] + [",".join(h.row()) for h in hints]
    return "\n".join(lines) + "\n"


def read_hints(path: str | os.PathLike[str]) -> list[FrameHint]:
    """The hints a CSV of :func:`format_hints` holds (``tuilabel hints -o``'s file); a row
    that is not one is a :class:`HintsFileError` naming its line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise HintsFileError(f"{p}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    lines = text.splitlines()
    if not lines or lines[0] != ",".join(COLUMNS):
        raise HintsFileError(f"{p}:1: expected the header {','.join(COLUMNS)}")
    out = []
    for n, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        try:
            if len(cells) != len(COLUMNS):
                raise ValueError(f"{len(cells)} fields, expected {len(COLUMNS)}")
            flags = tuple(f for f in cells[7].split(";") if f)
            if any(f not in FLAGS for f in flags):
                raise ValueError(f"flags {cells[7]!r}, expected some of {', '.join(FLAGS)}")
            frame, spots = int(cells[0]), int(cells[4])
            if frame < 0 or (out and frame <= out[-1].frame):
                raise ValueError(f"frame {cells[0]} after frame {out[-1].frame if out else -1}")
            values = [float(c) for c in (cells[1], cells[2], cells[3], cells[5])]
            motion = float(cells[6]) if cells[6] else float("nan")
            if not all(np.isfinite(values)):
                raise ValueError("a measure that is not a finite number")
        except ValueError as e:
            raise HintsFileError(f"{p}:{n}: {e}") from None
        sharp, ratio, glare, exposure = values
        out.append(FrameHint(frame, sharp, ratio, glare, spots, exposure, motion, flags))
    return out


def suggested_issues(hints: list[FrameHint], min_frames: int = 3) -> list[str]:
    """The issues a video's frames show: a flag on at least ``min_frames`` frames."""
    return [f for f in FLAGS if sum(1 for h in hints if f in h.flags) >= min_frames]
