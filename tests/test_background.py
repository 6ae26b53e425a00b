"""Background passes run at the lowest priority, on a thread of their own."""

from __future__ import annotations

import os
import sys
import threading

import pytest

from tuilabel.tui.background import BACKGROUND_NICE, run_low_priority, video_hints_low


def _nice() -> int:
    return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread priority: Linux")
def test_a_background_pass_and_the_threads_it_starts_yield_the_cpu_the_caller_does_not():
    """The pass (and a decoder's threads, which it starts) at nice 19; the caller, and the
    worker pool's thread it may be, keep their priority."""
    before = _nice()
    seen = {}

    def work():
        seen["pass"] = _nice()
        t = threading.Thread(target=lambda: seen.setdefault("child", _nice()))
        t.start()
        t.join()
        return "done"

    assert run_low_priority(work) == "done"
    assert seen["pass"] == max(before, BACKGROUND_NICE) and seen["child"] == seen["pass"]
    assert _nice() == before


def test_a_background_pass_hands_its_error_to_the_caller(tmp_path):
    with pytest.raises(ZeroDivisionError):
        run_low_priority(lambda: 1 / 0)
    from tuilabel.core.errors import TuilabelError

    with pytest.raises(TuilabelError, match="missing.mp4"):
        video_hints_low(tmp_path / "missing.mp4", cancel=lambda: False)


def test_the_hints_of_a_video_at_low_priority_are_its_hints():
    from pathlib import Path

    from tuilabel.core.frames import open_frames
    from tuilabel.core.hints import video_hints

    clip = Path(__file__).resolve().parents[1] / "sample_data" / "trail.mp4"
    with open_frames(clip, cache_bytes=0) as src:
        direct = video_hints(src)
    low = video_hints_low(clip, cancel=lambda: False)
    assert [repr(h) for h in low] == [repr(h) for h in direct]  # (repr: motion_px NaN)


# --------------------------------------------------------------------------- kept hints


def test_a_videos_hints_are_measured_once_and_again_when_it_changes(tmp_path, monkeypatch):
    """The labeler and the project's list measured a video's hints at every opening (a
    long 4K video: minutes, every time). Now they are kept in the cache folder: the same
    flags without a pass, a pass again when the video changes, none kept from a pass that
    was cancelled (a part of the video), and a cache folder that cannot be written only
    means measuring again."""
    import shutil
    from pathlib import Path

    from tuilabel.core.hints import suggested_issues
    from tuilabel.tui import hintcache

    video = tmp_path / "trail.mp4"
    shutil.copy(Path(__file__).resolve().parents[1] / "sample_data" / "trail.mp4", video)
    passes = []

    def counted(path, cancel):
        passes.append(path)
        return video_hints_low(path, cancel)

    monkeypatch.setattr(hintcache, "video_hints_low", counted)
    first = hintcache.video_hints_kept(video, lambda: False)
    again = hintcache.video_hints_kept(video, lambda: False)
    assert len(passes) == 1 and suggested_issues(first) == ["glare", "bright_spots"]
    assert [(h.frame, h.flags) for h in again] == [(h.frame, h.flags) for h in first if h.flags]
    assert suggested_issues(again) == suggested_issues(first)
    os.utime(video, ns=(1, 1))  # the video changed (another copy over it)
    hintcache.video_hints_kept(video, lambda: False)
    assert len(passes) == 2
    other = tmp_path / "other.mp4"
    shutil.copy(video, other)
    hintcache.video_hints_kept(other, lambda: True)  # cancelled: nothing kept
    assert hintcache.load(other) is None
    hintcache.cache_file(video).write_text("frame,junk\n")  # a cache file that is not one
    hintcache.video_hints_kept(video, lambda: False)
    assert len(passes) == 4 and hintcache.load(video) is not None
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where the cache folder would be")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    hintcache.video_hints_kept(video, lambda: False)  # no error: measured, not kept
    assert len(passes) == 5 and hintcache.load(video) is None
