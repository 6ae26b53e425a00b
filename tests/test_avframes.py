"""The labeler's frame source (PyAV, keyframe-exact seeks) gives frame i as sequential
decoding by OpenCV gives it, bit for bit, in any order of access: across keyframes, back
steps, long jumps, B-frames, H.264 and HEVC, and a variable frame rate (where frame i is the
i-th in presentation order, which only the index of timestamps knows)."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np
import pytest

av = pytest.importorskip("av")

from tuilabel.core.avframes import AvVideoFrames, quarter_turns  # noqa: E402
from tuilabel.core.errors import FrameSourceError  # noqa: E402
from tuilabel.core.frames import VideoFrames, open_frames  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GOP = 12


def _clip(path: Path, codec: str, n: int = 90, vfr: bool = False, pix_fmt: str = "yuv420p") -> Path:
    """A clip with a keyframe every GOP frames and B-frames: a textured square moving over
    a gradient, so that every frame differs. ``vfr``: irregular frame durations."""
    rng = np.random.default_rng(5)
    h, w = 96, 160
    yy, xx = np.mgrid[0:h, 0:w]
    base = np.dstack([xx * 255 // w, yy * 255 // h, (xx + yy) % 256]).astype(np.uint8)
    tex = rng.integers(0, 256, (24, 24, 3), dtype=np.uint8)
    with av.open(str(path), "w") as box:
        stream = box.add_stream(codec, rate=30)
        stream.width, stream.height, stream.pix_fmt = w, h, pix_fmt
        stream.time_base = Fraction(1, 900)
        params = {"keyint": GOP, "min-keyint": GOP, "scenecut": 0, "bframes": 3}
        key = "x264-params" if codec == "libx264" else "x265-params"
        stream.options = {key: ":".join(f"{k}={v}" for k, v in params.items())}
        if codec == "libx265":
            stream.options[key] += ":log-level=error"
        pts = 0
        for i in range(n):
            img = base.copy()
            x, y = (3 * i) % (w - 24), (2 * i) % (h - 24)
            img[y : y + 24, x : x + 24] = tex
            frame = av.VideoFrame.from_ndarray(img, format="rgb24")
            frame.pts = pts
            pts += int(rng.choice([20, 30, 45, 90])) if vfr else 30
            for packet in stream.encode(frame):
                box.mux(packet)
        for packet in stream.encode():
            box.mux(packet)
    return path


def _opencv_frames(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    out = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        out.append(frame)
    cap.release()
    return out


def _order(n: int, rng: np.random.Generator) -> list[int]:
    """An annotator's way through a video: steps on and back, jumps both ways."""
    out, i = [0], 0
    for _ in range(60):
        move = rng.choice(["next", "back", "jump", "near"])
        if move == "next":
            i += 1
        elif move == "back":
            i -= int(rng.integers(1, 4))
        elif move == "near":
            i += int(rng.integers(2, 2 * GOP))
        else:
            i = int(rng.integers(0, n))
        i = min(max(i, 0), n - 1)
        out.append(i)
    return out


CLIPS = [
    pytest.param("libx264", False, id="h264"),
    pytest.param("libx265", False, id="hevc"),
    pytest.param("libx264", True, id="h264-vfr"),
]


@pytest.mark.parametrize("codec,vfr", CLIPS)
def test_frames_are_opencvs_sequential_frames_in_any_order(tmp_path, codec, vfr):
    path = _clip(tmp_path / "clip.mp4", codec, vfr=vfr)
    want = _opencv_frames(path)
    with AvVideoFrames(path, cache_bytes=0) as src:
        assert len(src) == len(want) == 90
        assert src.keyframes() == list(range(0, 90, GOP))
        for i in _order(len(want), np.random.default_rng(1)):
            np.testing.assert_array_equal(src.read(i), want[i], err_msg=f"frame {i}")
        assert src.info.size_wh == (160, 96)


def test_sample_clip_and_real_walk_agree_with_opencv():
    paths = [ROOT / "sample_data" / "trail.mp4"]
    walk = ROOT.parent / "shared" / "data" / "walks" / "path-walk-b.mp4"
    if walk.exists():
        paths.append(walk)
    rng = np.random.default_rng(2)
    for path in paths:
        with VideoFrames(path, cache_bytes=0) as cv, AvVideoFrames(path, cache_bytes=0) as pa:
            assert (len(pa), pa.info.size_wh) == (len(cv), cv.info.size_wh)
            for i in _order(len(cv), rng)[:25]:
                np.testing.assert_array_equal(pa.read(i), cv.read(i), err_msg=f"{path} {i}")


def test_labeler_opens_videos_for_random_access(tmp_path):
    path = _clip(tmp_path / "clip.mp4", "libx264", n=30)
    with open_frames(path, random_access=True) as src:
        assert isinstance(src, AvVideoFrames)
    with open_frames(path) as src:  # batch readers go on with OpenCV
        assert isinstance(src, VideoFrames)
    with open_frames(path, random_access=True, gray_only=True) as src:
        assert isinstance(src, VideoFrames)


def test_bad_files_are_one_line_errors(tmp_path):
    text = tmp_path / "notes.mp4"
    text.write_text("not a video\n")
    with pytest.raises(FrameSourceError, match="notes.mp4: cannot open as a video"):
        AvVideoFrames(text)
    with pytest.raises(FrameSourceError, match="notes.mp4"):
        open_frames(text, random_access=True)  # and OpenCV, tried next, says so too
    path = _clip(tmp_path / "clip.mp4", "libx264", n=20)
    with AvVideoFrames(path) as src, pytest.raises(FrameSourceError, match="out of range"):
        src.read(20)


def _rotated(src: Path, out: Path, degrees: int) -> Path:
    """``src`` remuxed (no re-encoding) with a display matrix that turns it ``degrees``
    counter-clockwise, as a phone held upright writes its video."""
    with av.open(str(src)) as inp, av.open(str(out), "w") as box:
        ins = inp.streams.video[0]
        outs = box.add_stream_from_template(ins)
        if not hasattr(outs, "set_display_rotation"):
            pytest.skip("this PyAV cannot write a display matrix (Stream.set_display_rotation)")
        outs.set_display_rotation(degrees)
        for packet in inp.demux(ins):
            if packet.dts is None:
                continue
            packet.stream = outs
            box.mux(packet)
    return out


@pytest.mark.parametrize("degrees", [90, 180, 270])
def test_a_rotated_video_comes_upright_as_opencv_and_ffmpeg_show_it(tmp_path, degrees):
    """A phone's portrait video is stored sideways with a rotation to show it: the labeler's
    reader gave it sideways (848x480 for a 480x848 video), so its labels were in other
    coordinates than tuilabel track and export, which read it by OpenCV, upright. Now both
    give the same size and the same frames, each the stored frame turned as asked."""
    plain = _clip(tmp_path / "plain.mp4", "libx264", n=40)
    video = _rotated(plain, tmp_path / f"r{degrees}.mp4", degrees)
    stored = _opencv_frames(plain)
    upright = _opencv_frames(video)  # OpenCV turns it by the display matrix itself
    turns = degrees // 90
    assert upright[0].shape == np.rot90(stored[0], turns).shape
    assert all((u == np.rot90(f, turns)).all() for u, f in zip(upright, stored, strict=True))
    with av.open(str(video)) as box:
        frame = next(box.decode(video=0))
    assert quarter_turns(frame) == turns
    src = AvVideoFrames(video)
    seq = open_frames(video)  # what track and export read
    try:
        assert src.info.size_wh == seq.info.size_wh == upright[0].shape[1::-1]
        for i in (0, 5, 39, 13, 12, 2, 30):  # across keyframes, back and forth
            frame = src.read(i)
            assert frame.flags["C_CONTIGUOUS"] and (frame == upright[i]).all(), i
    finally:
        src.close()
        seq.close()


def test_ten_bit_hevc_frames_are_opencvs_too(tmp_path):
    """10-bit HEVC (a phone's HDR, an action camera's 10-bit mode): PyAV's default
    conversion to BGR differed from OpenCV's by up to 20 levels (the frames the labeler
    tracked on were not those tuilabel track and export read); bicubic, as OpenCV's, gives
    the same pixels."""
    try:
        video = _clip(tmp_path / "ten.mp4", "libx265", n=30, pix_fmt="yuv420p10le")
    except (av.FFmpegError, ValueError) as e:
        pytest.skip(f"this FFmpeg's libx265 writes no 10-bit: {e}")
    with av.open(str(video)) as box:
        assert box.streams.video[0].codec_context.pix_fmt == "yuv420p10le"
    want = _opencv_frames(video)
    src = AvVideoFrames(video)
    try:
        for i in (0, 7, 29, 3, 15):
            assert (src.read(i) == want[i]).all(), i
    finally:
        src.close()


def test_a_clip_with_an_edit_list_counts_and_numbers_only_the_frames_shown(tmp_path):
    """A clip cut without re-encoding (ffmpeg -ss ... -c copy, a phone's trim) keeps frames
    before its first, flagged to be decoded and not shown (an edit list). The header counts
    them; both readers took its count, and the labeler's indexed them as frames: its frame i
    was OpenCV's frame i - 1 (i - 7 on an ffmpeg cut of walk a, frames 1-3 "failed to
    decode"), and the last frames did not exist. Now both count and number the frames
    shown, as OpenCV decodes them one after another."""
    plain = _clip(tmp_path / "plain.mp4", "libx264", n=40)
    video = tmp_path / "cut.mp4"
    with av.open(str(plain)) as inp, av.open(str(video), "w") as box:
        ins = inp.streams.video[0]
        outs = box.add_stream_from_template(ins)
        for packet in inp.demux(ins):
            if packet.dts is None:
                continue
            packet.pts -= 7 * 30  # starts before 0: the muxer writes an edit list
            packet.dts -= 7 * 30
            packet.stream = outs
            box.mux(packet)
    with av.open(str(video)) as box:
        stream = box.streams.video[0]
        header = stream.frames
        flagged = sum(bool(p.is_discard) for p in box.demux(stream) if p.pts is not None)
    shown = _opencv_frames(video)
    assert flagged >= 1 and header == len(shown) + flagged  # the case at hand
    src = AvVideoFrames(video)
    seq = open_frames(video)
    try:
        assert src.info.frame_count == seq.info.frame_count == len(shown)
        for i in (len(shown) - 1, 0, 1, 20, 12, 2, 33):
            assert (src.read(i) == shown[i]).all(), i
        assert all((seq.read(i) == shown[i]).all() for i in range(len(shown)))
    finally:
        src.close()
        seq.close()


def _with_edits(src: Path, dst: Path, segments: list[tuple[int, int]]) -> None:
    """``src`` with its video's edit list made ``segments``: (first frame, frames shown)
    each; the box sizes that hold the list mended. Only the moov box changes, and it
    comes after the media (PyAV's muxer), so no sample moves."""
    import struct

    with av.open(str(src)) as box:
        pts = sorted(p.pts for p in box.demux(box.streams.video[0]) if p.pts is not None)
    tick = pts[1] - pts[0]  # a frame's duration in the media's time scale (mdhd's)
    data = src.read_bytes()

    def boxes(buf: bytes) -> list[tuple[bytes, bytes]]:
        out, i = [], 0
        while i < len(buf):
            size, kind = struct.unpack(">I4s", buf[i : i + 8])
            out.append((kind, buf[i + 8 : i + size]))
            i += size
        return out

    def pack(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I4s", 8 + len(body), kind) + body

    top = boxes(data)
    kinds = [k for k, _ in top]
    assert kinds.index(b"moov") > kinds.index(b"mdat")
    moov = dict(boxes(dict(top)[b"moov"]))
    movie_scale = struct.unpack(">I", moov[b"mvhd"][12:16])[0]

    def mended_trak(trak: bytes) -> bytes:
        parts = boxes(trak)
        mdia = dict(boxes(dict(parts)[b"mdia"]))
        if mdia[b"hdlr"][8:12] != b"vide":
            return trak
        media_scale = struct.unpack(">I", mdia[b"mdhd"][12:16])[0]
        elst = dict(boxes(dict(parts)[b"edts"]))[b"elst"]
        delay = struct.unpack(">i", elst[12:16])[0]  # (version 0) the B-frames' delay
        entries = b"".join(
            struct.pack(">IiHH", n * tick * movie_scale // media_scale, delay + first * tick, 1, 0)
            for first, n in segments
        )
        new_elst = pack(b"elst", struct.pack(">II", 0, len(segments)) + entries)
        return b"".join(pack(k, new_elst if k == b"edts" else b) for k, b in parts)

    body = b"".join(
        pack(k, mended_trak(b) if k == b"trak" else b) for k, b in boxes(dict(top)[b"moov"])
    )
    dst.write_bytes(b"".join(pack(k, body if k == b"moov" else b) for k, b in top))


@pytest.mark.parametrize(
    "segments",
    [
        [(0, 80)],  # trimmed at the end: the header counts the 20 frames after too
        [(0, 40), (50, 30)],  # a cut in the middle: 10 frames left out between
        [(5, 40), (70, 20)],  # both, and the start too
    ],
)
def test_an_edit_list_that_leaves_frames_out_at_the_end_or_in_the_middle(tmp_path, segments):
    """A trim at the end, or a cut in the middle (two edits), leaves samples in the file
    that the header counts and nothing shows. The frame count took the header's less those
    left out at the start: a cut in the middle counted 29 frames of 60 (the rest out of
    reach), a trim at the end more frames than there are; and a seek to the frame before a
    cut landed after it (it "failed to decode"). Now both readers count and
    number the frames shown, as OpenCV decodes them one after another: the plain clip's
    frames of each segment."""
    plain = _clip(tmp_path / "plain.mp4", "libx264", n=100)  # more than HEAD_PACKETS
    video = tmp_path / "edited.mp4"
    _with_edits(plain, video, segments)
    every = _opencv_frames(plain)
    shown = _opencv_frames(video)
    want = [every[f] for first, n in segments for f in range(first, first + n)]
    assert len(shown) == len(want) and all((a == b).all() for a, b in zip(shown, want, strict=True))
    src = AvVideoFrames(video)
    seq = open_frames(video)
    try:
        assert src.info.frame_count == seq.info.frame_count == len(want)
        for i in (len(want) - 1, 0, 39, 41, 3, len(want) // 2, 40, len(want) - 2):
            assert (src.read(i) == want[i]).all(), i
        assert all((seq.read(i) == want[i]).all() for i in range(len(want)))
    finally:
        src.close()
        seq.close()


def test_a_start_that_does_not_decode_is_not_taken_for_frame_0(tmp_path):
    """The reader decodes its first frame as it opens (for the display matrix) and keeps it
    as frame 0. Where the file's first keyframe is missing (a damaged start), the first frame
    that decodes is a later one: frame 0 must then fail to decode, as before, not be that
    frame."""
    from tuilabel.core.errors import FrameDecodeError

    plain = _clip(tmp_path / "plain.mp4", "libx264", n=40)
    video = tmp_path / "headless.mp4"
    with av.open(str(plain)) as inp, av.open(str(video), "w") as box:
        ins = inp.streams.video[0]
        outs = box.add_stream_from_template(ins)
        for n, packet in enumerate(p for p in inp.demux(ins) if p.dts is not None):
            if n == 0:
                assert packet.is_keyframe
                continue  # the first keyframe lost: frames up to the next one cannot decode
            packet.stream = outs
            box.mux(packet)
    src = AvVideoFrames(video)
    try:
        with pytest.raises(FrameDecodeError):
            src.read(0)
        # The frames from the next keyframe on are what OpenCV decodes of them.
        later = src.read(GOP + 2)
        assert later.shape == (96, 160, 3)
    finally:
        src.close()
