"""The frame hints of videos seen before, kept in the user's cache folder.

The hints pass decodes a whole video (:mod:`.background`): minutes for a long 4K one, and
the labeler ran it again every time a video was opened, and the project's list for every
video of the project at every start, so that on a season of 4K walks the list's
``suggested`` column never filled and a reopened video's attention frames (``n``) came
minutes late. The flagged frames of each video pass are kept here, keyed by the video's
path, size and time and by the thresholds that flagged them, so a changed video, or a
tuilabel that flags otherwise, measures afresh.

``$XDG_CACHE_HOME/tuilabel/hints`` (``~/.cache/tuilabel/hints``): one small CSV a video, in
the format of ``tuilabel hints -o`` (the flagged frames only: what the labeler uses). It
is a cache: a file it cannot read or write is measured afresh, never an error.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

from ..core.errors import TuilabelError
from ..core.hints import SETTINGS, FrameHint, format_hints, read_hints
from ..core.labels import atomic_write_text
from .background import video_hints_low
from .countcache import user_cache


def cache_folder() -> Path:
    return user_cache("hints")


def cache_file(video: Path) -> Path | None:
    """Where the hints of ``video`` as it is now are kept (None: it cannot be read)."""
    try:
        path = Path(video).resolve()
        st = path.stat()
    except OSError:
        return None
    key = f"{path}\0{st.st_size}\0{st.st_mtime_ns}\0{SETTINGS!r}"
    return cache_folder() / f"{hashlib.sha256(key.encode()).hexdigest()[:24]}.csv"


def load(video: Path) -> list[FrameHint] | None:
    """The flagged frames of ``video`` kept before, or None (never measured as it is now,
    or a cache file that does not read back)."""
    f = cache_file(video)
    if f is None or not f.is_file():
        return None
    try:
        return read_hints(f)
    except TuilabelError:
        return None


def save(video: Path, hints: list[FrameHint]) -> None:
    """Keep the flagged frames of ``video``'s hints (nothing where the cache folder cannot
    be written: a read-only home, a full disk)."""
    f = cache_file(video)
    if f is None:
        return
    try:
        f.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(f, format_hints([h for h in hints if h.flags]))
    except (OSError, TuilabelError):
        return


def video_hints_kept(video: Path, cancel: Callable[[], bool]) -> list[FrameHint]:
    """The hints of ``video``: kept from before, or measured by the background pass (and
    kept, unless the pass was cancelled: a part of the video is not its hints)."""
    kept = load(video)
    if kept is not None:
        return kept
    hints = video_hints_low(video, cancel)
    if not cancel():
        save(video, hints)
    return hints
