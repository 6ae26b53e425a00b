"""Shared fixtures: real data from ../shared/data, and small clips made in tmp_path."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

SHARED_DATA = Path(
    os.environ.get("TUILABEL_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


def shared(*parts: str) -> Path:
    """A path under ../shared/data; the test is skipped (with the reason) when it is absent,
    except under CI (``CI=true``), where missing real data is a failure: CI always has it."""
    p = SHARED_DATA.joinpath(*parts)
    if not p.exists():
        why = f"real test data not found: {p} (set TUILABEL_SHARED_DATA)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(why + "; under CI=true this is a failure, not a skip")
        pytest.skip(why)
    return p


def trail_photo(size_wh: tuple[int, int] = (960, 720)) -> np.ndarray:
    """A real forest-trail photograph (BGR) resized to ``size_wh``."""
    img = cv2.imread(str(shared("trail-stills", "forest_clean.png")), cv2.IMREAD_COLOR)
    assert img is not None
    return cv2.resize(img, size_wh, interpolation=cv2.INTER_AREA)


def affine_at(k: int, size_wh: tuple[int, int], shift=(0.37, 0.61), zoom=0.002) -> np.ndarray:
    """The known 2x3 map from frame 0 to frame k: sub-pixel drift and a slow zoom about the
    image centre."""
    w, h = size_wh
    s = 1.0 + zoom * k
    cx, cy = w / 2, h / 2
    return np.array(
        [[s, 0, cx - s * cx + shift[0] * k], [0, s, cy - s * cy + shift[1] * k]], dtype=np.float64
    )


def known_motion_frames(photo: np.ndarray, n: int, out_wh=(640, 480), **kw) -> list[np.ndarray]:
    """Frames of ``photo`` (cropped to ``out_wh`` at its centre) moved by :func:`affine_at`."""
    h, w = photo.shape[:2]
    ow, oh = out_wh
    x0, y0 = (w - ow) // 2, (h - oh) // 2
    frames = []
    for k in range(n):
        m = affine_at(k, (w, h), **kw)
        warped = cv2.warpAffine(
            photo, m, (w, h), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT_101
        )
        frames.append(np.ascontiguousarray(warped[y0 : y0 + oh, x0 : x0 + ow]))
    return frames


def known_positions(points_xy: np.ndarray, k: int, photo_wh, out_wh=(640, 480), **kw):
    """Where points of frame 0 (crop coordinates) are in frame k."""
    w, h = photo_wh
    ow, oh = out_wh
    off = np.array([(w - ow) // 2, (h - oh) // 2], float)
    m = affine_at(k, (w, h), **kw)
    full = np.asarray(points_xy, float) + off
    moved = full @ m[:, :2].T + m[:, 2]
    return moved - off


def write_video(path: Path, frames: list[np.ndarray], fps: float = 30.0) -> Path:
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    assert writer.isOpened(), "OpenCV has no MPEG-4 Part 2 writer"
    for f in frames:
        writer.write(f)
    writer.release()
    return path


def noise_frames(n: int, size_wh=(320, 240), seed: int = 0, drift=(0.8, 1.5)) -> list[np.ndarray]:
    """Smooth random texture drifting by ``drift`` px per frame: cheap, well textured."""
    rng = np.random.default_rng(seed)
    w, h = size_wh
    big = cv2.GaussianBlur((rng.random((h + 200, w + 200)) * 255).astype(np.uint8), (0, 0), 1.5)
    big = cv2.cvtColor(big, cv2.COLOR_GRAY2BGR)
    out = []
    for k in range(n):
        m = np.float32([[1, 0, -50 + drift[0] * k], [0, 1, -50 + drift[1] * k]])
        out.append(cv2.warpAffine(big, m, (w, h), flags=cv2.INTER_LINEAR))
    return out


@pytest.fixture(autouse=True)
def own_cache(tmp_path_factory, monkeypatch) -> Path:
    """Each test its own cache folder (the labeler keeps frame hints there): nothing of
    the user's is read or written, and no test sees another's hints."""
    folder = tmp_path_factory.mktemp("cache")
    monkeypatch.setenv("XDG_CACHE_HOME", str(folder))
    return folder


@pytest.fixture
def noise_video(tmp_path: Path) -> Path:
    """A 40-frame 320x240 mp4 of drifting texture."""
    return write_video(tmp_path / "drift.mp4", noise_frames(40))


@pytest.fixture
def nfs_locks(monkeypatch) -> None:
    """flock as an NFS client does it (flock(2), "NFS details"; Linux's nfs_flock): on a
    regular file, emulated by the server's byte-range locks, so an exclusive lock needs
    the file open to write, and a file opened to read gets EBADF. (Directories keep the
    local flock: NFS's directories have no flock of their own.) No NFS here to mount."""
    import errno
    import fcntl
    import stat

    real = fcntl.flock

    def flock(fd, op):
        regular = stat.S_ISREG(os.fstat(fd).st_mode)
        to_read = fcntl.fcntl(fd, fcntl.F_GETFL) & os.O_ACCMODE == os.O_RDONLY
        if op & fcntl.LOCK_EX and regular and to_read:
            raise OSError(errno.EBADF, os.strerror(errno.EBADF))
        return real(fd, op)

    monkeypatch.setattr(fcntl, "flock", flock)
