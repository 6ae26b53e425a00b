"""Random access into a video by PyAV (FFmpeg's libraries): the labeler's frame source.

OpenCV seeks a frame by jumping 16 frames before it and decoding on from the keyframe it lands
on, so a frame up to 16 frames after a keyframe costs the whole previous group of pictures
too (with a camera's 15-30 frame groups, most frames), and it decodes every frame on the way.
Here a seek goes to the keyframe at or before the frame itself, frames that no later frame
refers to (most B-frames) are not decoded on the way (FFmpeg's ``skip_frame``), and a jump
forward decodes on from where the decoder is when no keyframe lies between.

Frame ``i`` is the ``i``-th frame in presentation order, as sequential decoding (and
:class:`.frames.VideoFrames`, which ``tuilabel track`` reads) gives it: an index of every
frame's timestamp and of the keyframes is read from the file's packets (no decoding) on a
thread when the source opens; a seek waits for it (about 1.4 s an hour of 30 fps video here),
stepping on from frame 0 does not. The frames are those OpenCV gives, bit for bit (both are
FFmpeg's decoder and its BGR conversion, bicubic as OpenCV's for frames deeper than 8 bits;
turned upright by the display matrix as OpenCV turns them; tests/test_avframes.py checks).
"""

from __future__ import annotations

import bisect
import os
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .errors import FrameDecodeError, FrameSourceError
from .frames import DEFAULT_CACHE_BYTES, FrameSource, VideoInfo

#: A jump forward of at most this many frames decodes on even across a keyframe.
MAX_DECODE_AHEAD = 48


def available() -> bool:
    """Whether PyAV can be imported (it is a dependency; this keeps a broken install usable)."""
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


#: Packets read at the start of a video, past its first kept one, for the frames an edit
#: list leaves out there (see :func:`left_out`), where the demuxer's index is not to be had.
HEAD_PACKETS = 64


def left_out(path: str | os.PathLike[str], count: int) -> int:
    """How many of the ``count`` frames a video's header counts it does not show: an edit
    list's. A clip cut without re-encoding (``ffmpeg -ss ... -c copy``, a phone's trim)
    keeps the frames before its first from the keyframe they need, flagged to be decoded
    and not shown; a trim at the end leaves samples out, and a cut in the middle (two
    edits) those between, that the header counts still. An MP4/MOV demuxer's index holds
    every sample it decodes, those not shown flagged: its other entries are the frames
    shown, as decoding gives them (an hour's index: 23 ms). Without that index (an older PyAV),
    the first packets are read for those left out at the start only. 0 where PyAV cannot
    read the file (the readers say what is wrong)."""
    import av

    try:
        with av.open(str(path)) as box:
            stream = box.streams.video[0]
            entries = getattr(stream, "index_entries", None)
            if entries is not None and "mov" in box.format.name.split(","):
                return count - sum(1 for e in entries if not e.is_discard)
            found = kept = 0
            for packet in box.demux(stream):
                if packet.pts is None:
                    continue
                if getattr(packet, "is_discard", False):
                    found += 1
                else:
                    kept += 1
                    if kept >= HEAD_PACKETS:  # B-frames: a discarded one may come late
                        break
            return found
    except (av.FFmpegError, OSError, ValueError, IndexError):
        return 0


def display_turns(path: str | os.PathLike[str]) -> tuple[int, tuple[int, int]]:
    """A video's quarter turns to show it upright (:func:`quarter_turns` of its first
    frame) and its frames' stored size; (0, (0, 0)) where it does not open or decode."""
    import av

    try:
        with av.open(str(path)) as box:
            stream = box.streams.video[0]
            frame = next(box.decode(stream), None)
            size = (int(stream.codec_context.width), int(stream.codec_context.height))
    except (av.FFmpegError, OSError, ValueError, IndexError):
        return 0, (0, 0)
    return (quarter_turns(frame) if frame is not None else 0), size


def quarter_turns(frame) -> int:
    """How many quarter turns counter-clockwise (0-3) show a decoded frame upright: its
    display matrix's rotation (FFmpeg attaches the video's to every frame; PyAV 14.2 and
    later give its angle as VideoFrame.rotation)."""
    return round(frame.rotation / 90) % 4


class AvVideoFrames(FrameSource):
    """Frames of a video file decoded by PyAV, with keyframe-exact seeks."""

    def __init__(self, path: str | os.PathLike[str], cache_bytes: int = DEFAULT_CACHE_BYTES):
        import av

        super().__init__(cache_bytes)
        self.path = Path(path)
        try:
            self._container = av.open(str(self.path))
        except (av.FFmpegError, OSError, ValueError) as exc:
            raise FrameSourceError(
                f"{self.path}: cannot open as a video ({exc.__class__.__name__}: the file is "
                "not a format FFmpeg reads, or it is corrupt or truncated)"
            ) from None
        if not self._container.streams.video:
            self._container.close()
            raise FrameSourceError(f"{self.path}: the file has no video stream")
        self._stream = stream = self._container.streams.video[0]
        stream.thread_type = "AUTO"
        ctx = stream.codec_context
        rate = stream.average_rate or stream.guessed_rate
        fps = float(rate) if rate else 30.0
        self._pts: list[int] | None = None  # every frame's pts, presentation order
        self._keys: list[int] = []  # keyframes' pts, sorted
        self._index_error: str | None = None
        self._indexed = threading.Event()
        count = int(stream.frames or 0)
        if count > 0:  # the header counts the frames an edit list leaves out too
            count -= left_out(self.path, count)
        if count <= 0:  # no frame count in the header (MKV, WebM): the index counts
            self._build_index()
            count = len(self._pts or [])
        else:
            threading.Thread(target=self._build_index, name="tuilabel-index", daemon=True).start()
        if count <= 0 or not ctx.width or not ctx.height:
            self._container.close()
            raise FrameSourceError(f"{self.path}: the video has no decodable frames")
        self._skip_below: int | None = None  # pts under which non-reference frames are skipped
        self._frames: Iterator | None = self._decoded()  # frames from the decoder's position
        self._next = 0  # index of the frame self._frames yields next
        # A phone's video is stored as its sensor saw it, with a rotation to show it upright
        # (the display matrix): frames are given upright, as OpenCV and FFmpeg show them (a
        # portrait video had come out sideways here, its labels in other coordinates than
        # those tuilabel track and export read).
        first = self._first_frame()
        self._turns = quarter_turns(first) if first is not None else 0
        w, h = int(ctx.width), int(ctx.height)
        #: The frames as stored (width, height), before the turn that shows them upright.
        self.stored_wh = (w, h)
        self.info = VideoInfo(count, fps, (h, w) if self._turns % 2 else (w, h))
        if first is not None and self._next == 1:  # frame 0, decoded once: in the cache
            self.cache.put(0, self._upright(first))

    # ------------------------------------------------------------------ the index

    @property
    def turns(self) -> int:
        """The quarter turns counter-clockwise (0-3) that show the stored frames upright."""
        return self._turns

    def _build_index(self) -> None:
        import av

        try:
            with av.open(str(self.path)) as box:
                stream = box.streams.video[0]
                pts, keys, unseen = [], [], []
                for packet in box.demux(stream):
                    if packet.pts is None:
                        continue
                    if getattr(packet, "is_discard", False):  # (an edit list's: unseen)
                        unseen.append(packet.pts)
                    else:
                        pts.append(packet.pts)
                    if packet.is_keyframe:  # a seek may need one the edit list leaves out
                        keys.append(packet.pts)
            pts.sort()
            keys.sort()
            if pts and any(pts[0] <= t <= pts[-1] for t in unseen):
                # A cut in the middle (two edits): the frames that the part after it needs
                # decoded and does not show get timestamps among those of the frames
                # before it, which so come twice, and a seek to one landed after the cut
                # (frame 14 "failed to decode"). Every seek goes to the start then; steps
                # and jumps forward decode on, as from any keyframe.
                keys = keys[:1]
            self._pts, self._keys = pts, keys
        except (av.FFmpegError, OSError) as exc:
            self._index_error = f"{exc.__class__.__name__}: {exc}"
        finally:
            self._indexed.set()

    def _index(self) -> list[int]:
        """Every frame's pts (waits for the index thread)."""
        self._indexed.wait()
        if self._pts is None or len(self._pts) < self.info.frame_count:
            why = self._index_error or f"{len(self._pts or [])} frames with a timestamp"
            raise FrameSourceError(
                f"{self.path}: cannot index the video's frames for seeking ({why}; "
                f"expected {self.info.frame_count})"
            )
        return self._pts

    def keyframes(self) -> list[int]:
        """Indices of the keyframes (waits for the index)."""
        pts = self._index()
        return [bisect.bisect_left(pts, k) for k in self._keys]

    # ------------------------------------------------------------------ decoding

    def close(self) -> None:
        super().close()
        self._frames = None
        self._container.close()

    def _decoded(self) -> Iterator:
        """Frames from the decoder's position, skipping non-reference frames whose packets
        come before ``_skip_below``."""
        ctx = self._stream.codec_context
        for packet in self._container.demux(self._stream):
            below = self._skip_below
            skip = below is not None and packet.pts is not None and packet.pts < below
            ctx.skip_frame = "NONREF" if skip else "DEFAULT"
            yield from packet.decode()

    def _seek(self, idx: int) -> None:
        pts = self._index()
        key = self._keys[max(0, bisect.bisect_right(self._keys, pts[idx]) - 1)]
        self._container.seek(key, stream=self._stream, backward=True, any_frame=False)
        self._frames = self._decoded()
        self._next = bisect.bisect_left(pts, key)

    def _keyframe_between(self, a: int, b: int) -> bool:
        """A keyframe after frame a, at or before frame b (needs the index)."""
        pts = self._index()
        i = bisect.bisect_right(self._keys, pts[a])
        return i < len(self._keys) and self._keys[i] <= pts[b]

    def _decode(self, idx: int) -> np.ndarray:
        import av

        ahead = self._next <= idx and self._frames is not None
        if not ahead or (
            idx - self._next > MAX_DECODE_AHEAD and self._keyframe_between(self._next, idx)
        ):
            self._seek(idx)
        assert self._frames is not None
        target = self._pts[idx] if self._pts is not None else None
        self._skip_below = target
        try:
            while True:
                frame = next(self._frames, None)
                if frame is None:
                    return self._fail(idx, f"stream ended at frame {self._next}")
                at = self._where(frame, target)
                if at >= idx:
                    break
            self._skip_below = None
        except av.FFmpegError as exc:
            return self._fail(idx, f"{exc.__class__.__name__}: {exc}")
        if at > idx:  # the frame itself did not come (a damaged stream)
            return self._fail(idx, f"the decoder went from before it to frame {at}")
        self._next = idx + 1
        return self._upright(frame)

    def _first_frame(self):
        """The decoder's first frame (its display matrix tells how to turn the video), or
        None where none decodes. ``_next`` is 1 when it is frame 0 (its pts the stream's
        first); otherwise (a damaged start) the next read seeks, and says what is wrong."""
        import av

        try:
            frame = next(self._frames, None)
        except av.FFmpegError:
            frame = None
        first = self._pts[0] if self._pts else self._stream.start_time
        if frame is not None and frame.pts is not None and frame.pts == first:
            self._next = 1
        else:
            self._frames = None  # seek next time
        return frame

    def _upright(self, frame) -> np.ndarray:
        # Deeper than 8 bits (a phone's HDR, an action camera's 10-bit HEVC): bicubic, as
        # OpenCV converts, where the default differed by up to 20 levels. 8-bit frames are
        # the same pixels either way, and the default is faster (4K: ~3 ms against ~10).
        if frame.format.components[0].bits > 8:
            image = frame.reformat(format="bgr24", interpolation="BICUBIC").to_ndarray()
        else:
            image = frame.to_ndarray(format="bgr24")
        if self._turns:
            image = np.ascontiguousarray(np.rot90(image, self._turns))
        image.setflags(write=False)
        return image

    def _where(self, frame, target: int | None) -> int:
        """The index of a decoded frame: by its pts in the index, or (index not ready: only
        when stepping on from frame 0) one after the last."""
        if self._pts is not None and frame.pts is not None:
            at = bisect.bisect_left(self._pts, frame.pts)
        else:
            at = self._next
        self._next = at + 1
        return at

    def _fail(self, idx: int, detail: str) -> np.ndarray:
        self.bad_frames.add(idx)
        self._frames = None  # the decoder's position is unknown: seek next time
        self._skip_below = None
        raise FrameDecodeError(self.path, idx, detail)
