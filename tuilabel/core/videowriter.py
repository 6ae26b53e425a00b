"""Writing videos: the codec every OpenCV build writes and reads, and a writer that makes the
file appear only when it is complete (a temporary name, renamed at the end)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .errors import TuilabelError

#: The codec of the videos we write: MPEG-4 Part 2 ("mp4v"), which every OpenCV build
#: (opencv-python-headless included) both writes and reads; H.264 encoders are not bundled.
FOURCC = "mp4v"


class VideoOut:
    """A video written frame by frame to ``.NAME.partial.EXT`` and renamed to ``path`` when
    the ``with`` block ends without an error (an error leaves no half video under ``path``)."""

    def __init__(
        self, path: str | Path, fps: float, size_wh: tuple[int, int], bitrate: int | None = None
    ) -> None:
        self.path = Path(path)
        self.tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix or '.mp4'}")
        params: list[int] = []
        if bitrate and hasattr(cv2, "VIDEOWRITER_PROP_BITRATE"):
            params = [cv2.VIDEOWRITER_PROP_BITRATE, int(bitrate)]
        self.writer = cv2.VideoWriter(
            str(self.tmp), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*FOURCC), fps, size_wh, params
        )
        if not self.writer.isOpened():
            raise TuilabelError(f"{self.path}: OpenCV cannot write {FOURCC} video here")

    def write(self, frame_bgr: np.ndarray) -> None:
        self.writer.write(frame_bgr)

    def __enter__(self) -> VideoOut:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.writer.release()
        if exc_type is None:
            self.tmp.replace(self.path)
        else:
            self.tmp.unlink(missing_ok=True)
