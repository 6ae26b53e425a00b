"""Background passes over a whole video (the frame hints) at the lowest CPU priority.

The hints pass decodes every frame of a video on a decoder of its own: on a 4K video that
is a core or two for many minutes, and at the same priority it slows what the person waits
for, a jump (``g``) on the labeler's decoder most (2.5 s to a 4K frame deep in its group of
pictures while the pass ran, against 1.6 s for the decoder alone). So the pass runs on a
thread of its own at nice 19 (Linux: a thread's priority is its own, and the decoder's
threads, started by it, inherit it); it still takes every cycle nobody else wants. Not a
thread of Textual's worker pool: those go on to run other workers, which must keep their
priority.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

#: The niceness of a background pass (19: the lowest priority there is).
BACKGROUND_NICE = 19


def run_low_priority(fn: Callable[[], T]) -> T:
    """``fn()`` on a new thread at :data:`BACKGROUND_NICE` (where the system lets a thread
    have a priority of its own; elsewhere as it is), waited for; returns or raises what it
    did."""
    out: dict[str, object] = {}

    def body() -> None:
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), BACKGROUND_NICE)
        except (AttributeError, OSError):  # no per-thread priority here: run as it is
            pass
        try:
            out["value"] = fn()
        except BaseException as e:  # handed to the caller
            out["error"] = e

    thread = threading.Thread(target=body, name="tuilabel-background", daemon=True)
    thread.start()
    thread.join()
    if "error" in out:
        raise out["error"]  # type: ignore[misc]
    return out["value"]  # type: ignore[return-value]


def video_hints_low(path: Path, cancel: Callable[[], bool]):
    """The frame hints of the video at ``path`` (:func:`tuilabel.core.hints.video_hints`),
    on a decoder of its own, at the lowest priority."""
    from ..core.frames import open_frames
    from ..core.hints import video_hints

    def measure():
        with open_frames(path, cache_bytes=0) as src:
            return video_hints(src, cancel=cancel)

    return run_low_priority(measure)
