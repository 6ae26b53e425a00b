"""Frame sources: counts, random access equal to sequential reads, a bounded cache, errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import noise_frames, shared, write_video

import tuilabel.core.frames as frames_mod
from tuilabel.core.errors import FrameDecodeError, FrameSourceError
from tuilabel.core.frames import (
    ArrayFrames,
    FrameCache,
    FrameSource,
    ReadAhead,
    VideoFrames,
    VideoInfo,
    open_frames,
    videos_under,
)


def test_video_info(noise_video):
    with open_frames(noise_video) as src:
        assert src.info.frame_count == 40
        assert src.info.fps == pytest.approx(30.0)
        assert src.info.size_wh == (320, 240)
        assert src.read(0).shape == (240, 320, 3)
        assert src.gray(0).shape == (240, 320)


def test_random_access_equals_sequential_decoding(noise_video):
    cap = cv2.VideoCapture(str(noise_video))
    sequential = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        sequential.append(f)
    src = VideoFrames(noise_video, cache_bytes=0)  # no cache: every read decodes
    for idx in [30, 2, 17, 18, 39, 0, 25, 24, 5]:
        assert np.array_equal(src.read(idx), sequential[idx]), idx


def test_random_access_on_real_h264_walk():
    path = shared("walks", "path-walk-a.mp4")
    src = VideoFrames(path, cache_bytes=0)
    assert src.info.frame_count == 315 and src.info.size_wh == (848, 480)
    seq = {i: src.read(i).copy() for i in range(0, 140)}
    for idx in [120, 7, 64, 139, 63, 0]:
        assert np.array_equal(src.read(idx), seq[idx]), idx


@pytest.mark.parametrize("gray_only", [False, True])
def test_sequential_reads_never_seek(noise_video, monkeypatch, gray_only):
    """Nor after the luma check has read from the decoder when the source opened."""
    src = VideoFrames(noise_video, cache_bytes=0, gray_only=gray_only)
    assert src.luma_range == ("limited" if gray_only else None)
    seeks = []
    real_set = src._cap.set
    monkeypatch.setattr(src, "_cap", _Spy(src._cap, seeks, real_set))
    for i in range(40):
        src.read(i)
    assert seeks == []


class _Spy:
    def __init__(self, cap, log, real_set):
        self._cap, self._log, self._set = cap, log, real_set

    def set(self, prop, value):
        self._log.append((prop, value))
        return self._set(prop, value)

    def __getattr__(self, name):
        return getattr(self._cap, name)


def test_stepping_back_is_served_by_the_cache(noise_video, monkeypatch):
    src = VideoFrames(noise_video)
    for i in range(10):
        src.read(i)
    decodes = []
    monkeypatch.setattr(src, "_decode", lambda idx: decodes.append(idx))
    for i in range(9, -1, -1):
        src.read(i)
    assert decodes == []


def test_cache_is_bounded_in_bytes(noise_video):
    frame_bytes = 320 * 240 * 3
    src = VideoFrames(noise_video, cache_bytes=5 * frame_bytes + 10)
    rng = np.random.default_rng(0)
    for idx in rng.integers(0, 40, 120):
        src.read(int(idx))
        assert src.cache.nbytes <= src.cache.max_bytes
        assert len(src.cache) <= 5


def test_lru_evicts_least_recently_used():
    c = FrameCache(max_bytes=3 * 8)
    for i in range(3):
        c.put(i, np.zeros(8, np.uint8))
    c.get(0)  # 0 is now the most recent
    c.put(3, np.zeros(8, np.uint8))
    assert 0 in c and 1 not in c and 2 in c and 3 in c


def _address(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


def test_an_evicted_frame_nobody_holds_is_given_back_to_decode_into():
    c = FrameCache(max_bytes=2 * 8)
    c.put(0, np.full(8, 7, np.uint8))
    first = _address(c.get(0))
    c.put(1, np.zeros(8, np.uint8))
    c.put(2, np.zeros(8, np.uint8))  # evicts frame 0, which nothing else holds
    assert c.take_spare((4,), np.dtype(np.uint8)) is None  # another shape is no use
    spare = c.take_spare((8,), np.dtype(np.uint8))
    assert spare is not None and _address(spare) == first and spare.flags.writeable
    assert c.take_spare((8,), np.dtype(np.uint8)) is None  # given once


def test_an_evicted_frame_someone_holds_is_never_given_back():
    c = FrameCache(max_bytes=8)
    held = np.zeros(8, np.uint8)
    c.put(0, held)
    c.put(1, np.zeros(8, np.uint8))  # evicts the frame a caller holds
    c.put(2, np.ones(16, np.uint8)[:8].copy())
    base = np.zeros(8, np.uint8)
    view = base[2:]
    c.put(3, base)
    del base  # only the view keeps it now
    c.put(4, np.zeros(8, np.uint8))
    assert view.base is not None
    spare = c.take_spare((8,), np.dtype(np.uint8))
    while spare is not None:
        assert _address(spare) not in (_address(held), _address(view.base))
        spare = c.take_spare((8,), np.dtype(np.uint8))


def test_frames_held_by_a_reader_survive_the_decoder_reusing_evicted_frames(noise_video):
    """Frames decoded into evicted ones are right, and a frame (or a view of one) a reader
    still holds after the cache let it go is never written over."""
    reference = VideoFrames(noise_video, cache_bytes=0)
    truth = [reference.read(i).copy() for i in range(len(reference))]
    src = VideoFrames(noise_video, cache_bytes=2 * 320 * 240 * 3)
    held = src.read(0)
    corner = src.read(1)[:10, :10]
    for i in range(2, len(src)):
        assert np.array_equal(src.read(i), truth[i]), i
    with ReadAhead(src) as ahead:  # evicted and decoded on the read-ahead thread as well
        for i in range(len(src)):
            ahead.gray(i, i + 1 if i + 1 < len(src) else None)
    assert np.array_equal(held, truth[0])
    assert np.array_equal(corner, truth[1][:10, :10])
    assert not held.flags.writeable


def test_image_folder_in_name_order(tmp_path):
    frames = noise_frames(5, size_wh=(64, 48))
    for i, f in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"img_{i:03d}.png"), f)
    (tmp_path / "notes.txt").write_text("not an image")
    src = open_frames(tmp_path)
    assert src.info.frame_count == 5 and src.info.size_wh == (64, 48)
    assert np.array_equal(src.read(3), frames[3])


def test_videos_under_a_folder_are_found_at_any_depth_hidden_ones_left_out(tmp_path):
    """A project folder as cameras and teams keep it: a card's DCIM/100GOPRO, dated
    folders, the metadata files macOS leaves on exFAT cards (._NAME.MP4, not videos), a
    hidden folder, and a symlink back up the tree (not followed, or the walk never ends)."""
    names = [
        "walk.mp4",
        "2026-06-01/GX010001.MP4",
        "2026-06-01/._GX010001.MP4",
        "2026-06-02/GX010001.MP4",
        "2026-06-02/notes.txt",
        "card/DCIM/100GOPRO/GX010002.MP4",
        "card/DCIM/100GOPRO/GX010002.THM",
        ".trash/old.mp4",
        "zz.mov",
    ]
    for n in names:
        (tmp_path / n).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / n).write_bytes(b"")
    (tmp_path / "card" / "up").symlink_to(tmp_path, target_is_directory=True)
    found = [p.relative_to(tmp_path).as_posix() for p in videos_under(tmp_path)]
    assert found == [
        "2026-06-01/GX010001.MP4",
        "2026-06-02/GX010001.MP4",
        "card/DCIM/100GOPRO/GX010002.MP4",
        "walk.mp4",
        "zz.mov",
    ]
    # A home folder opened by mistake: one line, not a walk of the whole disk. (This tree
    # has 5 folders below it that are walked: the two days, card, DCIM, 100GOPRO.)
    assert len(videos_under(tmp_path, max_folders=5)) == 5
    with pytest.raises(FrameSourceError, match=r"more than 4 folders below it, which is not"):
        videos_under(tmp_path, max_folders=4)


def test_a_folder_that_cannot_be_read_is_said_not_left_out_unsaid(tmp_path, monkeypatch):
    """A subfolder one may not read (another person's, on a share): the batch tools' walk
    stops with one line naming it (a dataset would leave its videos out unsaid), the
    labeler's list gets it to say so and lists the rest. (Run as root, the folder is
    refused by the walk's scandir, as it is for a person without the right.)"""
    import os

    from tuilabel.core.frames import walk_project

    for day in ("a", "b"):
        (tmp_path / day).mkdir()
        (tmp_path / day / "walk.mp4").write_bytes(b"")
    real = os.scandir

    def scandir(path="."):
        if Path(path) == tmp_path / "b":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    with pytest.raises(
        FrameSourceError, match=r"/b: cannot read this folder \(Permission denied\)"
    ):
        list(walk_project(tmp_path))
    unreadable: list[Path] = []
    assert videos_under(tmp_path, unreadable=unreadable) == [tmp_path / "a" / "walk.mp4"]
    assert unreadable == [tmp_path / "b"]


@pytest.mark.parametrize(
    ("names", "order"),
    [
        # A HERO6+ card: by name every recording's first chapter came first.
        (
            ["GX010034.MP4", "GX010035.MP4", "GX020034.MP4", "GX030034.MP4", "GX020035.MP4"],
            ["GX010034.MP4", "GX020034.MP4", "GX030034.MP4", "GX010035.MP4", "GX020035.MP4"],
        ),
        # Before the HERO6: GOPR0034 is the first chapter, GP010034 the second; AVC (GH).
        (
            ["GOPR0034.MP4", "GOPR0035.MP4", "GP010034.MP4", "GH010036.MP4", "GH020036.MP4"],
            ["GH010036.MP4", "GH020036.MP4", "GOPR0034.MP4", "GP010034.MP4", "GOPR0035.MP4"],
        ),
        # Other names as they are; lower case too.
        (
            ["walk-b.mp4", "gx020001.mp4", "walk-a.mp4", "gx010001.mp4"],
            ["gx010001.mp4", "gx020001.mp4", "walk-a.mp4", "walk-b.mp4"],
        ),
    ],
)
def test_a_recordings_chapters_are_listed_together_and_in_order(tmp_path, names, order):
    for n in names:
        (tmp_path / "DCIM" / "100GOPRO").mkdir(parents=True, exist_ok=True)
        (tmp_path / "DCIM" / "100GOPRO" / n).write_bytes(b"")
    assert [p.name for p in videos_under(tmp_path)] == order


def test_image_of_another_size_is_reported_by_index(tmp_path):
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"{i}.png"), np.zeros((48, 64, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "3.png"), np.zeros((10, 10, 3), np.uint8))
    src = open_frames(tmp_path)
    with pytest.raises(
        FrameDecodeError, match=r"3\.png: frame 3 failed to decode .*expected 64x48"
    ):
        src.read(3)
    assert src.bad_frames == {3}


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: None, "no such file or folder"),
        (lambda p: p.write_bytes(b""), "the file is empty"),
        (lambda p: p.write_text("this is not a video\n" * 50), "cannot open as a video"),
    ],
)
def test_bad_video_files_give_one_clear_error(tmp_path, make, message):
    p = tmp_path / "clip.mp4"
    make(p)
    with pytest.raises(FrameSourceError) as e:
        open_frames(p)
    assert message in str(e.value) and str(p) in str(e.value) and "\n" not in str(e.value)


def test_empty_folder(tmp_path):
    with pytest.raises(FrameSourceError, match="holds no images"):
        open_frames(tmp_path)


def _cut_avi(tmp_path):
    """A 60-frame MJPG AVI cut in half. An AVI keeps its index at the end: frames past the
    cut fail one by one."""
    path = tmp_path / "cut.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (160, 120))
    for f in noise_frames(60, size_wh=(160, 120)):
        writer.write(f)
    writer.release()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


@pytest.mark.parametrize("gray_only", [False, True])
def test_truncated_video_reports_the_failing_frame(tmp_path, monkeypatch, gray_only):
    """Read as BGR, or as luma (the cut file is Motion JPEG, full range: read as luma here
    for the test's sake), frames past the cut fail one by one, each named."""
    monkeypatch.setattr(frames_mod, "LUMA_READ", ("limited", "full"))
    path = _cut_avi(tmp_path)
    try:
        src = open_frames(path, gray_only=gray_only)
    except FrameSourceError as e:  # some builds refuse the cut file outright: also clear
        assert str(path) in str(e)
        return
    assert src.luma_range == ("full" if gray_only else None)
    failures = []
    for i in range(src.info.frame_count):
        try:
            src.gray(i) if gray_only else src.read(i)
        except FrameDecodeError as e:
            failures.append(e.frame_idx)
            assert f"frame {i} failed to decode" in str(e)
    if src.info.frame_count == 60:
        assert failures, "frames past the cut must fail"
        assert min(failures) > 10 and failures == sorted(failures)


def test_out_of_range_index(noise_video):
    with pytest.raises(FrameSourceError, match=r"frame 40 is out of range .*0\.\.39"):
        open_frames(noise_video).read(40)


def test_video_written_here_reads_back(tmp_path):
    frames = noise_frames(3)
    path = write_video(tmp_path / "x.mp4", frames)
    src = open_frames(path)
    # Lossy codec: close to what was written, not equal.
    assert np.abs(src.read(1).astype(int) - frames[1]).mean() < 12


def test_read_ahead_gives_the_frames_asked_for_whatever_was_announced(noise_video):
    """A tracker's read-ahead: the frame asked for is that frame, whether the announced one
    was it (forwards, backwards), another one, or nothing; nothing is left decoding."""
    plain = open_frames(noise_video, cache_bytes=0)
    want = [plain.gray(i) for i in range(len(plain))]
    src = open_frames(noise_video, cache_bytes=0)
    calls = [(0, 1), (1, 2), (2, 3), (3, 20), (4, 5), (5, None), (30, 29), (29, 28), (28, 39)]
    with ReadAhead(src) as ahead:
        for idx, then in calls:
            np.testing.assert_array_equal(ahead.gray(idx, then), want[idx])
        np.testing.assert_array_equal(ahead.gray(39, 40), want[39])  # 40: past the end
        assert not ahead._pending
    assert ahead._pool is None


def test_read_ahead_reports_a_frame_that_fails_to_decode_when_it_is_asked_for(tmp_path):
    path = _cut_avi(tmp_path)
    try:
        src = open_frames(path, cache_bytes=0)
    except FrameSourceError:
        pytest.skip("this OpenCV build refuses the cut file outright")
    if src.info.frame_count != 60:
        pytest.skip("this OpenCV build counts only the frames before the cut")
    first_bad = None
    with ReadAhead(src) as ahead:
        for i in range(60):
            try:
                ahead.gray(i, i + 1)  # the failing frame is decoded ahead, on the worker
            except FrameDecodeError as e:
                first_bad = i
                assert e.frame_idx == i and f"frame {i} failed to decode" in str(e)
                break
    assert first_bad is not None and first_bad > 10


def test_one_source_read_from_several_threads_gives_each_its_frame(noise_video):
    """The labeler's screen, prefetch and tracking workers share one decoder."""
    import threading

    plain = open_frames(noise_video, cache_bytes=0)
    want = [plain.read(i) for i in range(len(plain))]
    src = open_frames(noise_video, cache_bytes=0)
    bad = []

    def reader(order):
        for i in order:
            if not np.array_equal(src.read(i), want[i]):
                bad.append(i)

    orders = [range(40), range(39, -1, -1), list(range(0, 40, 3)) * 2]
    threads = [threading.Thread(target=reader, args=(o,)) for o in orders]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert bad == []


class _Counting(ArrayFrames):
    """Frames in memory that note which ones were decoded, in order."""

    def __init__(self, n: int) -> None:
        super().__init__([np.full((8, 8, 3), i, np.uint8) for i in range(n)])
        self.decoded: list[int] = []

    def gray(self, idx: int) -> np.ndarray:
        self.decoded.append(idx)
        return super().gray(idx)


def test_read_ahead_decodes_two_frames_ahead_but_none_past_the_last():
    """A tracker reading frames 3..8 (its last) decodes each once, 8 included, nothing
    beyond; backwards alike; a jump is read ahead only where it lands."""
    src = _Counting(20)
    with ReadAhead(src, depth=2, last=8) as ahead:
        for f in range(3, 9):
            assert int(ahead.gray(f, f + 1 if f < 8 else None)[0, 0]) == f
            if f < 8:
                assert set(ahead._pending) <= {f + 1, f + 2}
    assert sorted(src.decoded) == list(range(3, 9))
    src = _Counting(20)
    with ReadAhead(src, depth=2, last=2) as ahead:
        for f in range(6, 1, -1):
            assert int(ahead.gray(f, f - 1 if f > 2 else None)[0, 0]) == f
    assert sorted(src.decoded) == list(range(2, 7))
    src = _Counting(30)
    with ReadAhead(src, depth=2) as ahead:
        ahead.gray(3, 20)
        assert list(ahead._pending) == [20]
        assert int(ahead.gray(20, None)[0, 0]) == 20
    assert sorted(src.decoded) == [3, 20]


def _written(path, fourcc, frames):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30.0, (320, 240))
    if not writer.isOpened():
        pytest.skip(f"OpenCV has no {fourcc} writer here")
    for f in frames:
        writer.write(f)
    writer.release()
    return path


@pytest.mark.parametrize(
    "fourcc, name, found",
    [
        ("mp4v", "limited.mp4", "limited"),  # MPEG-4 Part 2: luma in 16..235
        ("MJPG", "full.avi", "full"),  # Motion JPEG: luma in 0..255
        ("FFV1", "bgr.avi", None),  # lossless BGR: no luma plane to read
    ],
)
@pytest.mark.parametrize("read", [frames_mod.LUMA_READ, ("limited", "full")])
def test_gray_only_gives_the_gray_frames_bgr_decoding_gives(
    tmp_path, monkeypatch, fourcc, name, found, read
):
    """``tuilabel track``'s source decodes luma and skips BGR where the luma plane is the
    gray it would compute (to rounding), in the range it finds, and decodes BGR where it is
    not or the range is not one it reads; sequential, random and cached reads, on the
    read-ahead thread too, all give those frames."""
    monkeypatch.setattr(frames_mod, "LUMA_READ", read)
    frames = noise_frames(30)
    frames[12] = np.zeros_like(frames[12])  # a flat frame: both tables fit it
    path = _written(tmp_path / name, fourcc, frames)
    assert frames_mod.luma_range(path, VideoFrames(path).info) == found
    ref = VideoFrames(path, cache_bytes=0)
    want = [ref.gray(i) for i in range(len(ref))]
    src = VideoFrames(path, cache_bytes=3 * 320 * 240, gray_only=True)
    luma = found in read
    assert src.luma_range == (found if luma else None)
    for idx in [*range(len(src)), 20, 3, 29, 0, 12, 13, 28]:
        got = src.gray(idx)
        assert got.shape == (240, 320) and got.dtype == np.uint8
        diff = cv2.absdiff(got, want[idx])
        assert diff.max() <= (4 if luma else 0) and diff.mean() < 2.0, idx
        assert src.read(idx).shape == (240, 320, 3)
    with ReadAhead(src) as ahead:  # decoded on the read-ahead thread, into evicted frames
        held = ahead.gray(0, 1)
        first = held.copy()
        for i in range(1, len(src)):
            got = ahead.gray(i, i + 1 if i + 1 < len(src) else None)
            assert cv2.absdiff(got, want[i]).max() <= 4
    assert np.array_equal(held, first)


def test_gray_only_falls_back_to_bgr_when_the_luma_plane_is_not_the_gray(noise_video, monkeypatch):
    """A luma plane that does not give the gray frames (here: every table made wrong) is
    never used: the source decodes BGR and gives exactly the gray of the plain source."""
    wrong = {k: (255 - v).astype(np.uint8) for k, v in frames_mod._LUMA_TABLES.items()}
    monkeypatch.setattr(frames_mod, "_LUMA_TABLES", wrong)
    src = VideoFrames(noise_video, gray_only=True)
    ref = VideoFrames(noise_video)
    assert src.luma_range is None
    for i in (0, 9, 39, 5):
        assert np.array_equal(src.gray(i), ref.gray(i))


def test_gray_only_tracks_the_points_the_bgr_frames_give(noise_video):
    """The point tracker and the labeler's tracker follow the same points from luma frames
    as from BGR frames (the gray differs by rounding only)."""
    from tuilabel.core.labels import FrameLabel
    from tuilabel.core.track import TrackConfig, propagate

    fast, ref = VideoFrames(noise_video, gray_only=True), VideoFrames(noise_video)
    assert fast.luma_range == "limited"
    start = FrameLabel.single(np.column_stack([np.linspace(150, 170, 6), np.linspace(160, 30, 6)]))
    for cfg in (TrackConfig(), TrackConfig.robust()):
        a, b = propagate(fast, 0, start, 39, cfg), propagate(ref, 0, start, 39, cfg)
        assert a.stop is None and b.stop is None and set(a.frames) == set(b.frames)
        gaps = [np.abs(a.frames[f].paths[0].xy - b.frames[f].paths[0].xy) for f in a.frames]
        assert np.max(gaps) < 0.1, cfg.method


def test_gray_only_decodes_the_real_walks_as_bgr():
    """The GoPro walks are full range, which OpenCV converts slower than to BGR: tuilabel
    track reads them as the labeler does, the same frames."""
    path = shared("walks", "path-walk-a.mp4")
    src = VideoFrames(path, gray_only=True)
    assert frames_mod.luma_range(path, src.info) == "full"
    assert src.luma_range is None
    assert np.array_equal(src.gray(100), VideoFrames(path).gray(100))


class _CountingGray(FrameSource):
    """Gray frames that count their decodes, with the default caches."""

    def __init__(self, frames) -> None:
        super().__init__()
        self._frames, self.decodes = frames, []
        h, w = frames[0].shape
        self.path = Path("<counting>")
        self.info = VideoInfo(len(frames), 30.0, (w, h))

    def _decode(self, idx):
        self.decodes.append(idx)
        return self._frames[idx]


def test_frames_reduced_for_the_tracker_keep_their_own_byte_budget():
    """A tracker on a big video asks for frames reduced to its working level: each is
    cv2.pyrDown applied that many times to the gray frame, kept in a cache of its own within
    its byte budget, so that going over the frames again (a backward blend) decodes none."""
    rng = np.random.default_rng(0)
    src = _CountingGray([rng.integers(0, 256, (720, 1280), np.uint8) for _ in range(10)])
    assert src.reduced.max_bytes == frames_mod.REDUCED_CACHE_BYTES
    src.cache = FrameCache(0)  # no decoded frames kept: every miss decodes
    src.reduced = FrameCache(4 * 640 * 360, spares=0)  # four 640x360 frames
    for i in range(10):
        got = src.gray_reduced(i, 1)
        np.testing.assert_array_equal(got, cv2.pyrDown(src._frames[i]))
        assert src.reduced.nbytes <= src.reduced.max_bytes
    assert len(src.reduced) == 4 and all(i in src.reduced for i in range(6, 10))
    src.decodes.clear()
    for i in range(9, 5, -1):  # back over the last four: no decode
        src.gray_reduced(i, 1)
    assert src.decodes == []
    twice = src.gray_reduced(9, 2)  # another level: reduced again, the old ones dropped
    np.testing.assert_array_equal(twice, cv2.pyrDown(cv2.pyrDown(src._frames[9])))
    assert src.decodes == [9] and len(src.reduced) == 1
    assert src.gray_reduced(3, 0) is src._frames[3]  # level 0 is the gray frame itself
    with ReadAhead(src, level=1) as ahead:  # the tracker's read-ahead reads them reduced
        assert ahead.gray(4, 5).shape == (360, 640)


def test_at_4k_the_view_and_the_tracker_keep_300_recent_frames_within_their_budgets():
    """Issue 26: a 4K frame is 25 MB as decoded (~20 in the decoder's 512 MiB); what the
    labeler keeps of each recent frame is what it draws (the frame view's pixels at 160x45,
    with the source pixels around the cursor for the loupe) and what its tracker reads (the
    frame reduced to 960x540): 300 or more of each fit their budgets, which they keep."""
    from tuilabel.core.lk import TrackConfig
    from tuilabel.tui.overlay import Fit, frame_image, neighbourhood
    from tuilabel.tui.widgets import VIEW_CACHE_BYTES, ViewCache

    rng = np.random.default_rng(1)
    frame = rng.integers(0, 256, (2160, 3840, 3), np.uint8)
    fit = Fit((3840, 2160), (126, 2 * 43))  # the frame view beside the loupe at 160x45
    small = frame_image(frame, fit)
    near = neighbourhood(frame, np.array([1900.0, 1700.0]))
    entry = small.nbytes + near.pixels.nbytes
    views = ViewCache(VIEW_CACHE_BYTES)
    for i in range(400):
        views.put(i, (small, near), entry)
        assert views.nbytes <= VIEW_CACHE_BYTES
    assert len(views) == 400  # every one of them
    level = TrackConfig.robust().work_level((3840, 2160))
    reduced = cv2.pyrDown(cv2.pyrDown(frame[:, :, 0]))
    assert level == 2 and reduced.shape == (540, 960)
    kept = FrameCache(frames_mod.REDUCED_CACHE_BYTES, spares=0)
    for i in range(400):
        kept.put(i, reduced)
        assert kept.nbytes <= kept.max_bytes
    assert len(kept) >= 300
