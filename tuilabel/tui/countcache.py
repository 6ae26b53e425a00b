"""The video list's figures of files seen before, kept in the user's cache folder.

The project's list shows each video's frame count and the labeled frames of its label
files (the person's own, and the other annotators'). Within a session each is worked out
again only when its file changes; between sessions they were all worked out afresh at
every start, in the background: every video opened, every label file read (9.4 s for a
project of 300 short walks, each video of a 4K season ~0.1 s to open), the list's columns
"…" meanwhile. Here each figure is kept with the file's size and time, so a start finds
those of the files that did not change at once.

``$XDG_CACHE_HOME/tuilabel/counts`` (``~/.cache/tuilabel/counts``): one small JSON file a
file and figure, named by a hash of the file's path and what is counted, written over when
the file changes. It is a cache: one it cannot read or write is worked out afresh, never
an error.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from pathlib import Path

#: Made anew when a figure is counted otherwise (stop 40: an edit list's frames), so that
#: a figure kept by an older tuilabel is not taken for one of this.
VERSION = 2


def user_cache(name: str) -> Path:
    """``$XDG_CACHE_HOME/tuilabel/NAME`` (``~/.cache/tuilabel/NAME``): where the labeler
    keeps what it can work out again (these counts, the frame hints)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "tuilabel" / name


def cache_folder() -> Path:
    return user_cache("counts")


def _file(path: Path, kind: str) -> Path:
    key = f"{Path(path).absolute()}\0{kind}\0{VERSION}"
    return cache_folder() / f"{hashlib.sha256(key.encode()).hexdigest()[:24]}.json"


def kept(path: Path, kind: str, stamp: tuple[int, int]) -> int | float | None:
    """The ``kind`` figure of ``path`` kept when the file had ``stamp`` (its time and
    size), else None (not kept, kept of another state of the file, or unreadable)."""
    try:
        data = json.loads(_file(path, kind).read_text())
        if data["path"] == str(Path(path).absolute()) and tuple(data["stamp"]) == tuple(stamp):
            value = data["value"]
            return value if isinstance(value, int | float) else None
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def keep(path: Path, kind: str, stamp: tuple[int, int], value: int | float) -> None:
    """Keep the ``kind`` figure of ``path`` as it is at ``stamp`` (nothing where the cache
    folder cannot be written: a read-only home, a full disk)."""
    f = _file(path, kind)
    record = {"path": str(Path(path).absolute()), "stamp": list(stamp), "value": value}
    tmp = f.with_name(f".{f.stem}.{os.getpid()}.{threading.get_ident()}.partial")
    try:  # (a figure lost in a crash is worked out again: no fsync, a hundred a second)
        f.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(record) + "\n")
        os.replace(tmp, f)
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:  # (no folder to write it in at all)
            pass
