"""Frame sources: a video file or a folder of images, read by frame index.

Sequential reads (idx, idx + 1, ...) decode straight on and never seek. Any other access goes
through a byte-bounded LRU cache, so stepping back a frame after the first visit costs nothing,
and memory stays bounded however long the video is.
"""

from __future__ import annotations

import os
import re
import sys
import threading
from collections import OrderedDict
from collections.abc import Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .errors import FrameDecodeError, FrameSourceError

# OpenCV's own log lines (and FFmpeg's, through it) would clutter our one-line errors.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")  # (read at its first log line)
_logging = getattr(getattr(cv2, "utils", None), "logging", None)
if _logging is not None:
    _logging.setLogLevel(_logging.LOG_LEVEL_SILENT)

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")

#: Default cache bound: 512 MiB holds ~190 decoded 1280x720 frames; fits any laptop.
DEFAULT_CACHE_BYTES = 512 * 1024 * 1024
#: The cache of frames reduced for a tracker (:meth:`FrameSource.gray_reduced`): 160 MiB,
#: 300 frames of 960x540, where a 4K or 1080p frame is tracked.
REDUCED_CACHE_BYTES = 160 * 1024 * 1024

#: A forward jump of at most this many frames decodes on (grab) instead of seeking.
_MAX_GRAB_AHEAD = 48


@dataclass(frozen=True)
class VideoInfo:
    """What a frame source holds: frame count, frame rate and frame size (width, height)."""

    frame_count: int
    fps: float
    size_wh: tuple[int, int]

    @property
    def width(self) -> int:
        return self.size_wh[0]

    @property
    def height(self) -> int:
        return self.size_wh[1]


def _sole_reference_count() -> int:
    """What ``sys.getrefcount`` says of an array held by one local name only (the count
    :meth:`FrameCache.put` sees for an evicted frame nobody else holds)."""
    probe = np.empty(0)
    return sys.getrefcount(probe)


_SOLE = _sole_reference_count() if hasattr(sys, "getrefcount") else None


class FrameCache:
    """An LRU cache of frames keyed by index, bounded by the bytes it holds.

    A frame it evicts that nothing else refers to any more (no caller, no view of it) is
    kept as a spare, at most ``spares`` of them, for the decoder to write the next frame
    into (:meth:`take_spare`). Fresh memory for every frame costs page faults: 1280x720
    frames decoded on the read-ahead thread and kept here took 85-140 faults each, 14 with
    spares, and 0.2-0.3 ms less CPU a frame (bench/track.py's hard clip, one process, the
    two alternating). A spare is not counted in ``max_bytes``.
    """

    def __init__(self, max_bytes: int = DEFAULT_CACHE_BYTES, spares: int = 2) -> None:
        self.max_bytes = int(max_bytes)
        self.max_spares = int(spares)
        self._frames: OrderedDict[int, np.ndarray] = OrderedDict()
        self._spares: list[np.ndarray] = []
        self.nbytes = 0

    def get(self, idx: int) -> np.ndarray | None:
        frame = self._frames.get(idx)
        if frame is not None:
            self._frames.move_to_end(idx)
        return frame

    def put(self, idx: int, frame: np.ndarray) -> None:
        if frame.nbytes > self.max_bytes:
            return
        old = self._frames.pop(idx, None)
        if old is not None:
            self.nbytes -= old.nbytes
        self._frames[idx] = frame
        self.nbytes += frame.nbytes
        while self.nbytes > self.max_bytes:
            _, evicted = self._frames.popitem(last=False)
            self.nbytes -= evicted.nbytes
            # Only this name refers to it: no reader can see it change. (A caller still
            # holding it, or a view of it, counts; such a frame is left to them.)
            if (
                _SOLE is not None
                and len(self._spares) < self.max_spares
                and evicted.flags.owndata
                and sys.getrefcount(evicted) == _SOLE
            ):
                self._spares.append(evicted)

    def take_spare(self, shape: tuple[int, ...], dtype: np.dtype) -> np.ndarray | None:
        """A writable evicted frame of this shape and type that nobody else holds, or None."""
        for i, spare in enumerate(self._spares):
            if spare.shape == shape and spare.dtype == dtype:
                del self._spares[i]
                spare.setflags(write=True)
                return spare
        return None

    def __contains__(self, idx: int) -> bool:
        return idx in self._frames

    def __len__(self) -> int:
        return len(self._frames)

    def clear(self) -> None:
        self._frames.clear()
        self._spares.clear()
        self.nbytes = 0


class FrameSource:
    """Base of the frame sources: frames by index, BGR uint8 arrays of shape (H, W, 3)."""

    path: Path
    info: VideoInfo

    def __init__(self, cache_bytes: int = DEFAULT_CACHE_BYTES) -> None:
        self.cache = FrameCache(cache_bytes)
        #: Gray frames reduced for a tracker, at ``_reduced_level`` (see gray_reduced).
        self.reduced = FrameCache(REDUCED_CACHE_BYTES if cache_bytes else 0, spares=0)
        self._reduced_level = 0
        #: Indices of frames that failed to decode, for reporting.
        self.bad_frames: set[int] = set()
        # One decoder, several readers (the labeler's screen, its prefetch and tracking
        # workers, a tracker's read-ahead): one read at a time.
        self._lock = threading.RLock()

    def __len__(self) -> int:
        return self.info.frame_count

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.cache.clear()

    def _check_index(self, idx: int) -> int:
        idx = int(idx)
        if not 0 <= idx < self.info.frame_count:
            raise FrameSourceError(
                f"{self.path}: frame {idx} is out of range (the source has frames "
                f"0..{self.info.frame_count - 1})"
            )
        return idx

    def _frame(self, idx: int) -> np.ndarray:
        """The frame at ``idx`` as decoded (BGR, or gray for a source that decodes gray)."""
        idx = self._check_index(idx)
        with self._lock:
            frame = self.cache.get(idx)
            if frame is None:
                frame = self._decode(idx)
                frame.setflags(write=False)
                self.cache.put(idx, frame)
        return frame

    def read(self, idx: int) -> np.ndarray:
        """The frame at ``idx`` as a BGR array; raises FrameDecodeError if it cannot decode."""
        frame = self._frame(idx)
        return frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)

    def gray(self, idx: int) -> np.ndarray:
        """The frame at ``idx`` as a single-channel uint8 array (for tracking)."""
        frame = self._frame(idx)
        return frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)

    def gray_reduced(self, idx: int, level: int) -> np.ndarray:
        """The gray frame at ``idx`` reduced ``level`` times by ``cv2.pyrDown`` (the level
        of its pyramid a tracker works on, see ``TrackConfig.work_size``). Reduced frames
        are kept in their own byte-bounded cache (``reduced``), so that a tracker going
        over frames again (a backward blend, a second ``t``) decodes no 4K frame twice."""
        if level <= 0:
            return self.gray(idx)
        idx = self._check_index(idx)
        with self._lock:
            if level != self._reduced_level:
                self.reduced.clear()
                self._reduced_level = level
            frame = self.reduced.get(idx)
        if frame is not None:
            return frame
        frame = self.gray(idx)
        for _ in range(level):
            frame = cv2.pyrDown(frame)
        frame.setflags(write=False)
        with self._lock:
            if level == self._reduced_level:
                self.reduced.put(idx, frame)
        return frame

    def _decode(self, idx: int) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class ReadAhead:
    """Grayscale frames for a reader that goes through them in order (a tracker): while the
    reader works on one frame, the next ones it will want are decoded on a worker thread
    (OpenCV's decoder releases the GIL), so decoding and tracking overlap on two cores.

    ``gray(idx, then)`` returns frame ``idx`` (raising what :meth:`FrameSource.gray` raises)
    and starts decoding ``then`` (None: nothing more is wanted) and, when ``then`` is the
    next frame either way, the ``depth - 1`` frames after it in that direction, but none
    past ``last`` (the last frame the reader will want, when it knows). Two frames ahead
    keep the decoder busy while the reader takes one frame and asks for the next, a gap
    that one frame ahead leaves idle (the point tracker on bench/track.py's clips, one
    process alternating the two: 0.69-0.74 -> 0.74-0.79 of decode-only on two cores). Use it
    as a context manager: leaving it waits for decodes still under way.
    """

    def __init__(
        self, source: FrameSource, depth: int = 2, last: int | None = None, level: int = 0
    ) -> None:
        self.source = source
        self.depth = max(1, int(depth))
        self.last = last
        self.level = level  # frames reduced this many times (FrameSource.gray_reduced)
        self._pool: ThreadPoolExecutor | None = None
        self._pending: OrderedDict[int, Future[np.ndarray]] = OrderedDict()

    def __enter__(self) -> ReadAhead:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _wanted(self, idx: int, then: int | None) -> list[int]:
        if then is None:
            return []
        step = then - idx
        count = self.depth if abs(step) == 1 else 1
        out = []
        for k in range(count):
            f = then + k * step
            if not 0 <= f < self.source.info.frame_count:
                break
            if self.last is not None and k > 0 and (f - self.last) * step > 0:
                break
            out.append(f)
        return out

    def gray(self, idx: int, then: int | None = None) -> np.ndarray:
        mine = self._pending.pop(idx, None)
        wanted = self._wanted(idx, then)
        for f in [f for f in self._pending if f not in wanted]:
            fut = self._pending.pop(f)
            fut.cancel() or fut.exception()  # let it finish, ignore it
        read = self.source.gray_reduced
        frame = mine.result() if mine is not None else read(idx, self.level)
        if wanted and self._pool is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="tuilabel-read-ahead")
        for f in wanted:
            if f not in self._pending:
                self._pending[f] = self._pool.submit(read, f, self.level)
        return frame

    def close(self) -> None:
        pending, self._pending = self._pending, OrderedDict()
        for fut in pending.values():
            if not fut.cancel():
                fut.exception()  # wait: the decoder is the source's, in use until then
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


#: Decoded luma (Y) to the gray ``cvtColor(BGR2GRAY)`` gives of the BGR frame FFmpeg makes
#: from it: limited "TV" range (16..235, most encoders' default) is stretched to 0..255; full
#: range (JPEG-style: Motion JPEG, GoPro's H.264) is Y itself.
_LUMA_TABLES = {
    "full": np.arange(256, dtype=np.uint8),
    "limited": np.clip(np.round((np.arange(256) - 16) * 255 / 219), 0, 255).astype(np.uint8),
}
#: The ranges whose luma plane :class:`VideoFrames` reads for ``gray_only``. Not full range:
#: OpenCV hands a full-range (yuvj) plane over through swscale, and on the shared GoPro walks
#: that took 1.6-2.3 ms a frame against 0.5-0.8 ms for BGR and ``cvtColor``.
LUMA_READ = ("limited",)


def _luma_agrees(luma: np.ndarray, gray: np.ndarray) -> float | None:
    """Mean absolute difference when ``luma`` is ``gray`` up to rounding, else None: at most
    2 levels on average and more than 4 levels at no more than 1 pixel in 1000."""
    err = cv2.absdiff(luma, gray)
    mean = float(err.mean())
    if mean <= 2.0 and np.count_nonzero(err > 4) <= err.size // 1000:
        return mean
    return None


def luma_range(path: str | os.PathLike[str], info: VideoInfo) -> str | None:
    """Which of :data:`_LUMA_TABLES` takes this video's decoded luma plane to the gray its
    BGR frames give, found by decoding frames both ways, or None when neither does (a pixel
    format whose first plane is not 8-bit luma, or a colour matrix unlike both).

    Frame 0 decides unless both tables fit it (a flat frame); then the middle frame does.
    """
    w, h = info.size_wh
    caps = [
        cv2.VideoCapture(str(path), cv2.CAP_FFMPEG),
        cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0]),
    ]
    try:
        if not all(c.isOpened() for c in caps):
            return None
        fits: dict[str, float] = {}
        for idx in sorted({0, info.frame_count // 2}):
            if idx:
                for c in caps:
                    c.set(cv2.CAP_PROP_POS_FRAMES, idx)
            (ok_bgr, bgr), (ok_y, luma) = (c.read() for c in caps)
            if not (ok_bgr and ok_y) or bgr is None or luma is None:
                return None
            if luma.shape != (h, w) or luma.dtype != np.uint8 or bgr.shape != (h, w, 3):
                return None
            gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
            fits = {}
            for name, table in _LUMA_TABLES.items():
                mean = _luma_agrees(cv2.LUT(luma, table), gray)
                if mean is not None:
                    fits[name] = mean
            if len(fits) != 2:
                break
        return min(fits, key=fits.__getitem__) if fits else None
    finally:
        for c in caps:
            c.release()


class VideoFrames(FrameSource):
    """Frames of a video file decoded by OpenCV (FFmpeg backend).

    ``gray_only``: for a reader that wants gray frames only (``tuilabel track``), decode the
    luma plane and skip FFmpeg's conversion to BGR: on bench/track.py's 1280x720 clip, 1.6-1.8
    ms of CPU a frame instead of 2.5-2.9 ms for BGR and ``cvtColor``. The gray frames are
    those :meth:`gray` gives otherwise, to rounding: :func:`luma_range` checks it on the
    video's own frames when it opens, and where they are not, or the range is not one of
    :data:`LUMA_READ`, the source decodes BGR as usual. With luma, the cache holds gray
    frames, three times as many in the same bytes, and :meth:`read` makes BGR from them.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        cache_bytes: int = DEFAULT_CACHE_BYTES,
        gray_only: bool = False,
    ):
        super().__init__(cache_bytes)
        self.path = Path(path)
        self._cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        #: The luma range read (gray_only, checked, one of LUMA_READ), else None: BGR.
        self.luma_range: str | None = None
        self._table: np.ndarray | None = None  # what makes the luma read gray (None: as is)
        self._raw: np.ndarray | None = None
        if not self._cap.isOpened():
            raise FrameSourceError(
                f"{self.path}: cannot open as a video (not a format OpenCV/FFmpeg decodes, "
                "or the file is corrupt or truncated)"
            )
        count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        fps = float(self._cap.get(cv2.CAP_PROP_FPS)) or 30.0
        w = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        h = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self._next = 0  # index of the frame the next cap.read() returns
        if count > 0:  # the header counts the frames an edit list leaves out too
            from . import avframes

            if avframes.available():
                count -= avframes.left_out(self.path, count)
        if count <= 0 or w <= 0 or h <= 0:
            count = self._count_by_decoding()
        if count <= 0 or w <= 0 or h <= 0:
            self._cap.release()
            raise FrameSourceError(f"{self.path}: the video has no decodable frames")
        self.info = VideoInfo(count, fps, (w, h))
        if gray_only and (found := luma_range(self.path, self.info)) in LUMA_READ:
            luma_cap = cv2.VideoCapture(
                str(self.path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0]
            )
            if luma_cap.isOpened():
                self._cap.release()
                self._cap, self.luma_range = luma_cap, found
                self._table = None if found == "full" else _LUMA_TABLES[found]

    def _count_by_decoding(self) -> int:
        n = 0
        while self._cap.grab():
            n += 1
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self._next = 0
        return n

    def close(self) -> None:
        super().close()
        self._cap.release()

    def _decode(self, idx: int) -> np.ndarray:
        if not (self._next <= idx <= self._next + _MAX_GRAB_AHEAD):
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, idx)
            self._next = idx
        while self._next < idx:
            if not self._cap.grab():
                return self._fail(idx, f"stream ended while skipping to it at frame {self._next}")
            self._next += 1
        w, h = self.info.size_wh
        if self.luma_range is None:
            ok, frame = self._cap.read(self.cache.take_spare((h, w, 3), np.dtype(np.uint8)))
        elif self._table is None:
            ok, frame = self._cap.read(self.cache.take_spare((h, w), np.dtype(np.uint8)))
        else:
            ok, self._raw = self._cap.read(self._raw)
            frame = None
            if ok:  # a spare only for a frame that came
                spare = self.cache.take_spare((h, w), np.dtype(np.uint8))
                frame = cv2.LUT(self._raw, self._table, dst=spare)
        if not ok or frame is None:
            return self._fail(idx, "no data: the file may be truncated or corrupt")
        self._next = idx + 1
        return frame

    def _fail(self, idx: int, detail: str) -> np.ndarray:
        self.bad_frames.add(idx)
        # The decoder position is unknown now: force a seek on the next access.
        self._next = -(_MAX_GRAB_AHEAD + 2)
        raise FrameDecodeError(self.path, idx, detail)


class ImageFolderFrames(FrameSource):
    """Frames from a folder of images, in file-name order."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        fps: float = 30.0,
        cache_bytes: int = DEFAULT_CACHE_BYTES,
    ) -> None:
        super().__init__(cache_bytes)
        self.path = Path(path)
        self.files = sorted(
            p for p in self.path.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
        )
        if not self.files:
            raise FrameSourceError(
                f"{self.path}: the folder holds no images ({', '.join(IMAGE_SUFFIXES)})"
            )
        first = cv2.imread(str(self.files[0]), cv2.IMREAD_COLOR)
        if first is None:
            raise FrameSourceError(f"{self.files[0]}: cannot decode the image")
        h, w = first.shape[:2]
        self.info = VideoInfo(len(self.files), float(fps), (w, h))

    def _decode(self, idx: int) -> np.ndarray:
        file = self.files[idx]
        frame = cv2.imread(str(file), cv2.IMREAD_COLOR)
        if frame is None:
            self.bad_frames.add(idx)
            raise FrameDecodeError(file, idx, "cannot decode the image")
        if frame.shape[1::-1] != self.info.size_wh:
            self.bad_frames.add(idx)
            w, h = self.info.size_wh
            raise FrameDecodeError(
                file, idx, f"size {frame.shape[1]}x{frame.shape[0]}, expected {w}x{h}"
            )
        return frame


class ArrayFrames(FrameSource):
    """Frames held in memory (tests, generated clips)."""

    def __init__(self, frames: list[np.ndarray] | np.ndarray, fps: float = 30.0, name="<memory>"):
        super().__init__(cache_bytes=0)
        self.path = Path(name)
        self._frames = [f if f.ndim == 3 else cv2.cvtColor(f, cv2.COLOR_GRAY2BGR) for f in frames]
        if not self._frames:
            raise FrameSourceError(f"{name}: no frames")
        h, w = self._frames[0].shape[:2]
        self.info = VideoInfo(len(self._frames), float(fps), (w, h))

    def _decode(self, idx: int) -> np.ndarray:
        return self._frames[idx]


#: A project's folder with more subfolders than this is not a project (a home folder or
#: a disk's root opened by mistake): said so, not walked for minutes.
MAX_PROJECT_FOLDERS = 5000


def walk_project(
    folder: str | os.PathLike[str],
    max_folders: int = MAX_PROJECT_FOLDERS,
    unreadable: list[Path] | None = None,
) -> Iterator[tuple[Path, list[str]]]:
    """``(folder, its files' names)`` for ``folder`` and each of its subfolders at any
    depth, top first, hidden files and folders left out (``._GX010001.MP4`` is the
    metadata macOS writes beside every file it copies to an exFAT card, not a video).
    Symlinked folders are not followed (a link back up would walk the tree for ever).
    More than ``max_folders`` folders below it: a :class:`FrameSourceError`. A folder
    that cannot be read is a :class:`FrameSourceError` too (a dataset or an agreement
    would leave its videos out unsaid), or with ``unreadable``, put there and passed."""
    folder = Path(folder)

    def cannot_read(e: OSError) -> None:
        if unreadable is None:
            raise FrameSourceError(
                f"{e.filename}: cannot read this folder ({e.strerror}); its videos and "
                "label files would be left out"
            )
        unreadable.append(Path(e.filename))

    for n, (root, dirs, files) in enumerate(os.walk(folder, onerror=cannot_read)):
        if n > max_folders:
            raise FrameSourceError(
                f"{folder}: more than {max_folders} folders below it, which is not a folder "
                "of walks; open the folder that holds the videos"
            )
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        yield Path(root), sorted(f for f in files if not f.startswith("."))


#: A GoPro's file names: ``GX010034.MP4`` is chapter 01 of recording 0034 (GH for AVC,
#: GX for HEVC, GL a low-resolution proxy); a long recording goes on in chapters
#: ``GX020034.MP4``, ``GX030034.MP4``. Cameras before the HERO6: ``GOPR0034.MP4``, then
#: ``GP010034.MP4``, ``GP020034.MP4``.
_GOPRO = re.compile(r"^(G[HXLP])(\d\d)(\d{4})(\..*)$|^GOPR(\d{4})(\..*)$", re.IGNORECASE)


def recording_order(name: str) -> tuple[str, int]:
    """A sort key that keeps a recording's chapters together and in order: a GoPro's
    ``GX010034, GX020034, GX010035`` (by name, every recording's first chapter came first,
    then every second one); any other name as it is."""
    m = _GOPRO.match(name)
    if m is None:
        return name, 0
    if m.group(5) is not None:  # GOPR0034: the first chapter, GP010034 the next
        return f"GP{m.group(5)}{m.group(6)}".upper(), 0
    kind, chapter, number, rest = m.group(1, 2, 3, 4)
    return f"{kind}{number}{rest}".upper(), int(chapter)


def images_alone(names: Iterable[str]) -> bool:
    """Whether files of these names are a folder of frames: images, and no video (a camera's
    folder of photos beside its videos is a folder of videos)."""
    suffixes = {Path(n).suffix.lower() for n in names}
    return bool(suffixes & set(IMAGE_SUFFIXES)) and not suffixes & set(VIDEO_SUFFIXES)


#: Files an ``export`` writes at a dataset's top (masks, coco, yolo): the folders of
#: frames below it are the dataset's images, not walks.
DATASET_FILES = ("manifest.csv", "annotations.json", "data.yaml")


def videos_under(
    folder: str | os.PathLike[str],
    max_folders: int = MAX_PROJECT_FOLDERS,
    unreadable: list[Path] | None = None,
    image_folders: list[Path] | None = None,
) -> list[Path]:
    """The videos in ``folder`` and in its subfolders (a camera card's ``DCIM/100GOPRO``,
    a team's dated folders), sorted by their path below ``folder``, a recording's chapters
    together (:func:`recording_order`); see :func:`walk_project`. ``image_folders``: the
    subfolders holding images and no video (a time-lapse, the photos of a walk) are put
    there, those of an export's dataset left out (a folder with :data:`DATASET_FILES`
    above them): they are not listed as videos, which the caller may say."""
    folder = Path(folder)
    found = []
    datasets: set[Path] = set()
    for root, files in walk_project(folder, max_folders, unreadable):
        found += [root / f for f in files if Path(f).suffix.lower() in VIDEO_SUFFIXES]
        if image_folders is None:
            continue
        if any(f in DATASET_FILES for f in files):
            datasets.add(root)
        if (
            root != folder
            and images_alone(files)
            and not any(up in datasets for up in root.parents)
        ):
            image_folders.append(root)

    def key(p: Path) -> tuple[tuple[str, int], ...]:
        *up, name = p.relative_to(folder).parts
        return (*((part, 0) for part in up), recording_order(name))

    return sorted(found, key=key)


def open_frames(
    path: str | os.PathLike[str],
    cache_bytes: int = DEFAULT_CACHE_BYTES,
    gray_only: bool = False,
    random_access: bool = False,
) -> FrameSource:
    """Open a video file or a folder of images as a frame source (``gray_only``: a video
    decodes gray frames for a reader that wants nothing else, see :class:`VideoFrames`;
    ``random_access``: for a reader that jumps about (the labeler), a video is read by
    :class:`.avframes.AvVideoFrames`, whose seeks go to the keyframe before the frame).

    Raises FrameSourceError with a one-line message naming the file when it is missing,
    not a video, or has no frames.
    """
    p = Path(path)
    if not p.exists():
        raise FrameSourceError(f"{p}: no such file or folder")
    if p.is_dir():
        return ImageFolderFrames(p, cache_bytes=cache_bytes)
    if p.stat().st_size == 0:
        raise FrameSourceError(f"{p}: the file is empty")
    if not os.access(p, os.R_OK):
        raise FrameSourceError(f"{p}: permission denied")
    if random_access and not gray_only:
        from . import avframes

        if avframes.available():
            try:
                return avframes.AvVideoFrames(p, cache_bytes=cache_bytes)
            except FrameSourceError:
                pass  # OpenCV may still read it (and says why not in its own words)
    return VideoFrames(p, cache_bytes=cache_bytes, gray_only=gray_only)
