"""What every subcommand shares: progress, Ctrl-C, argument types, and the output rules."""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from ..core.errors import LabelLockedError, OutputError
from ..core.labels import atomic_write_text
from ..core.locking import held_by
from ..core.store import journal_path
from ..core.values import BadValue, number, show

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
#: The trackers ``--tracker`` names (kept here, not imported from core.lk: parsing the
#: command line loads no OpenCV); core.lk.TrackConfig.named makes each.
TRACKERS = ("robust", "points", "thesis")


class OneLineParser(argparse.ArgumentParser):
    """argparse with its errors in one line (no usage block), exit status 2, and no
    abbreviated options: ``--n 80`` is not quietly taken for ``--no-fb-check``."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # type: ignore[override]
        message = " ".join(message.split())
        self.exit(EXIT_BAD_INPUT, f"tuilabel: error: {message} (see {self.prog} --help)\n")


def arg_number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    integer: bool = False,
) -> Callable[[str], float | int]:
    """An argparse ``type`` that takes a finite number in range (:func:`number`)."""

    def parse(text: str) -> float | int:
        try:
            return number(text, "value", lo=lo, hi=hi, lo_open=lo_open, integer=integer)
        except BadValue as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    parse.__name__ = "whole number" if integer else "number"
    return parse


#: A max path width in source pixels: positive, and no wider than any frame we read.
WIDTH = arg_number(0, 100_000, lo_open=True)
#: A horizon row: checked against the frame's height once the video is known.
HORIZON = arg_number(0, 100_000)


def size_wh(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size {text!r} is not WIDTHxHEIGHT (e.g. 1280x720)"
        ) from None
    if not (16 <= w <= 7680 and 16 <= h <= 4320) or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"size {text!r}: even width and height, 16..7680x4320")
    return w, h


_STEM = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._ -]{0,127}$")


def file_stem(text: str) -> str:
    """A name that becomes one file in a folder: no separators, no ``..``, no hidden file."""
    if not _STEM.match(text) or ".." in text:
        raise argparse.ArgumentTypeError(
            f"name {show(text)}: use letters, digits, '.', '_', '-' or spaces, no '/' or '..' "
            "(it names a file inside the output folder)"
        )
    return text


class Progress:
    """Progress of long work on stderr: one rewritten line on a terminal, else every 10%."""

    def __init__(self, what: str, min_total: int = 100, stream=None) -> None:
        self.what = what
        self.min_total = min_total
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._last_decile = -1
        self._last_t = 0.0

    def __call__(self, done: int, total: int) -> None:
        if total < self.min_total:
            return
        if self.tty:
            now = time.monotonic()
            if done < total and now - self._last_t < 0.1:
                return
            self._last_t = now
            end = "\n" if done >= total else ""
            self.stream.write(f"\r{self.what} {done}/{total}{end}")
            self.stream.flush()
        else:
            decile = done * 10 // max(total, 1)
            if decile != self._last_decile:
                self._last_decile = decile
                self.stream.write(f"{self.what} {done}/{total}\n")
                self.stream.flush()


class Interrupt:
    """Turns Ctrl-C into a cancel flag, so that work already done can still be saved."""

    def __init__(self) -> None:
        self.cancelled = False
        self._old: Callable | int | None = None

    def __enter__(self) -> Interrupt:
        self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if self.cancelled:  # a second Ctrl-C: stop at once
            raise KeyboardInterrupt
        self.cancelled = True

    def __exit__(self, *exc: object) -> None:
        signal.signal(signal.SIGINT, self._old)

    def __call__(self) -> bool:
        return self.cancelled


def note(text: str) -> None:
    print(f"tuilabel: note: {text}", file=sys.stderr)


# --------------------------------------------------------------------------- outputs


def same_file(a: Path, b: Path) -> bool:
    """The same file (by inode), or the same path when either does not exist."""
    try:
        if os.path.samefile(a, b):
            return True
    except OSError:
        pass
    return os.path.abspath(a) == os.path.abspath(b)


def check_outputs(outputs: Iterable[Path | None], inputs: Iterable[Path | None]) -> None:
    """Refuse, in one line, an output that is one of the inputs (same file or same path),
    and an output that is a label file a writer holds or whose journal has unsaved edits."""
    ins = [Path(i) for i in inputs if i is not None]
    for out in outputs:
        if out is None:
            continue
        out = Path(out)
        for i in ins:
            if same_file(out, i):
                raise OutputError(
                    f"{out}: is also an input ({i}); writing it would destroy it, give "
                    "another output path"
                )
        guard_label_file(out)


def guard_label_file(path: Path) -> None:
    """``path`` may be overwritten only when no writer holds it and no journal of unsaved
    edits lies beside it."""
    j = journal_path(path)
    state = held_by(j)
    if state is None:
        return
    holder, size = state
    if holder is not None:
        raise LabelLockedError(f"{path}: is open in {holder}; not overwritten")
    if size:
        raise OutputError(
            f"{path}: has unsaved labeling edits in {j.name}; not overwritten (open it "
            "in the labeler to fold them in, or choose another output path)"
        )


def write_output(path: Path, text: str, inputs: Iterable[Path | None] = ()) -> None:
    """Write one output file atomically after :func:`check_outputs`."""
    check_outputs([path], inputs)
    atomic_write_text(path, text)
