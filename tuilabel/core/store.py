"""A label file with its edit journal and its lock: the one way labels are written.

``<file>.journal`` holds, one JSON line each, the edits committed since the file was last
saved; every line is fsynced before :meth:`LabelStore.commit` returns, so a crash loses no
committed edit. The journal is also the lock: every writer of a label file (the labeler,
``tuilabel track``, ...) holds ``flock`` on it while it writes, so a second writer is refused
with the holder's name and pid, and no one unlinks a journal someone else is writing.

Journal lines::

    {"base": "<sha256 of the label file when the journal began>"}    (first line)
    {"frames": {"<frame>": [{"xy": [[x, y], ...], "ids": [...], "source": "...",
                              "width": null}, ...] | null, ...},
     "decided": {"<frame>": "a" | "b" | "mean" | "edited" | "auto" | null, ...}}

(``decided`` only in a consensus file's journal: how those frames were decided.)

Reading heals instead of refusing: a torn last line (a crash mid-append: that edit never
returned) is dropped, a bad line anywhere else is skipped and, when the store takes the lock,
copied to ``<file>.journal.rejected``; every entry passes the checks a CSV row passes.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BadRowsError, LabelFileChangedError, LabelFileError
from .labels import (
    MAX_FRAME,
    MAX_POINTS,
    BadRow,
    FrameLabel,
    Labels,
    RowError,
    assemble_path,
    atomic_write_text,
    check_decided,
    check_point,
    checked_text,
    fsync_dir,
    parse_labels,
    read_text_file,
    unreadable_rows,
    whole_number,
)
from .locking import lock_file
from .splice import FrameSpans, changed_frames, frame_spans, splice

#: A journal line longer than this is not one we wrote (ten points of ten paths fit easily).
MAX_JOURNAL_LINE = 1 << 20


#: From this size on, a save copies the rows of the frames nobody changed from the file as it
#: was read or written (:mod:`.splice`) instead of formatting every row again.
SPLICE_MIN_BYTES = 1 << 20


def bad_rows_path(label_path: str | os.PathLike[str]) -> Path:
    """A new side file for a label file's refused rows: ``<file>.bad-rows.csv``, or
    ``<file>.bad-rows.2.csv``, … when that exists (one is never overwritten)."""
    p = Path(label_path)
    side = p.with_name(p.name + ".bad-rows.csv")
    n = 2
    while side.exists():
        side = p.with_name(f"{p.name}.bad-rows.{n}.csv")
        n += 1
    return side


JOURNAL_SUFFIX = ".journal"  # a label file's journal: its name and this


def journal_path(label_path: str | os.PathLike[str]) -> Path:
    p = Path(label_path)
    return p.with_name(p.name + JOURNAL_SUFFIX)


def rejected_path(label_path: str | os.PathLike[str]) -> Path:
    p = Path(label_path)
    return p.with_name(p.name + ".journal.rejected")


# --------------------------------------------------------------------------- entries


def frame_to_json(label: FrameLabel | None) -> object:
    if label is None:
        return None
    return [
        {
            "xy": [list(pt) for pt in p.points],
            "ids": list(p.ids),
            "source": p.source,
            "width": p.width,
        }
        for p in label.paths
    ]


def frame_from_json(
    frame: object, obj: object, size_wh: tuple[int, int] | None
) -> tuple[int, FrameLabel | None]:
    """One journaled frame, checked as a CSV row is; :class:`RowError` otherwise."""
    if not isinstance(frame, str):  # a JSON object's keys are text
        raise RowError(f"frame {frame!r} is not a whole number")
    f = whole_number(frame, "frame", MAX_FRAME)
    if obj is None:
        return f, None
    if not isinstance(obj, list):
        raise RowError(f"frame {frame}: expected a list of paths or null")
    if len(obj) > 1000:
        raise RowError(f"frame {frame}: {len(obj)} paths")
    paths = []
    for p_idx, p in enumerate(obj):
        if not isinstance(p, dict):
            raise RowError(f"frame {frame} path {p_idx}: expected an object")
        xy, ids = p.get("xy"), p.get("ids")
        if not isinstance(xy, list) or not isinstance(ids, list) or len(xy) != len(ids):
            raise RowError(f"frame {frame} path {p_idx}: expected lists xy and ids of one length")
        if len(xy) > MAX_POINTS:
            raise RowError(f"frame {frame} path {p_idx}: {len(xy)} points, at most {MAX_POINTS}")
        rows = []
        for i, (pt, pid) in enumerate(zip(xy, ids, strict=True)):
            if not isinstance(pt, list) or len(pt) != 2:
                raise RowError(f"frame {frame} path {p_idx} point {i}: expected [x, y]")
            _, _, _, x, y, source, ident, width = check_point(
                f, p_idx, i, pt[0], pt[1], p.get("source", "manual"), pid,
                p.get("width"), size_wh,
            )  # fmt: skip
            rows.append((i, x, y, source, ident, width))
        # An empty path keeps its place: the paths after it keep their numbers.
        paths.append(assemble_path(rows) if rows else None)
    return f, FrameLabel.placed(paths)


@dataclass(frozen=True)
class JournalEntry:
    """One committed edit: frames set (None: cleared) and, in a consensus file, decisions."""

    frames: dict[int, FrameLabel | None]
    decided: dict[int, str | None] = field(default_factory=dict)


@dataclass
class JournalScan:
    """What a journal holds: its good entries, its bad lines, and where a torn tail starts."""

    base: str | None = None
    entries: list[JournalEntry] = field(default_factory=list)
    bad: list[tuple[int, bytes, str]] = field(default_factory=list)  # (line, raw, why)
    torn_at: int | None = None  # byte offset of an unterminated last line


def scan_journal(data: bytes, size_wh: tuple[int, int] | None) -> JournalScan:
    """Parse journal bytes; never raises on content, whatever it is."""
    scan = JournalScan()
    pos = 0
    line_no = 0
    while pos < len(data):
        end = data.find(b"\n", pos)
        line_no += 1
        if end < 0:
            scan.torn_at = pos
            break
        raw = data[pos:end]
        pos = end + 1
        if not raw.strip():
            continue
        try:
            entry = _entry(raw, size_wh)
        except RowError as e:
            scan.bad.append((line_no, raw, str(e)))
            continue
        if isinstance(entry, str):
            if line_no == 1:
                scan.base = entry
        else:
            scan.entries.append(entry)
    return scan


def _entry(raw: bytes, size_wh) -> JournalEntry | str:
    if len(raw) > MAX_JOURNAL_LINE:
        raise RowError(f"a line of {len(raw)} bytes")
    try:
        obj = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise RowError("not UTF-8 text") from None
    except RecursionError:
        raise RowError("JSON nested too deeply") from None
    except ValueError as e:
        raise RowError(f"not JSON ({e})") from None
    if isinstance(obj, dict) and set(obj) == {"base"} and isinstance(obj["base"], str):
        return obj["base"]
    if not isinstance(obj, dict) or not isinstance(obj.get("frames"), dict):
        raise RowError('expected {"frames": {...}}')
    frames = dict(frame_from_json(k, v, size_wh) for k, v in obj["frames"].items())
    decided = obj.get("decided", {})
    if not isinstance(decided, dict):
        raise RowError('expected "decided": {"<frame>": "a" | ... | null}')
    how: dict[int, str | None] = {}
    for k, v in decided.items():
        f = whole_number(k, "frame", MAX_FRAME)
        how[f] = check_decided(v)
    return JournalEntry(frames, how)


#: A commit bigger than this (a blend over thousands of frames, a consensus file's first
#: decisions) is journaled as several lines, each well under :data:`MAX_JOURNAL_LINE`.
JOURNAL_CHUNK = 256 << 10


def journal_lines(
    edits: Mapping[int, FrameLabel | None], decided: Mapping[int, str | None]
) -> list[str]:
    """One commit as journal lines: one line, or, for a big commit, several (by frame)."""
    items = [("frames", f, json.dumps(frame_to_json(v), separators=(",", ":")))
             for f, v in edits.items()]  # fmt: skip
    items += [("decided", f, json.dumps(v)) for f, v in decided.items()]
    lines: list[str] = []
    part: dict[str, list[str]] = {"frames": [], "decided": []}
    size = 0

    def flush() -> None:
        line = '{"frames":{' + ",".join(part["frames"]) + "}"
        if part["decided"]:
            line += ',"decided":{' + ",".join(part["decided"]) + "}"
        lines.append(line + "}")

    for kind, f, text in items:
        if size and size + len(text) > JOURNAL_CHUNK:
            flush()
            part, size = {"frames": [], "decided": []}, 0
        part[kind].append(f'"{f}":{text}')
        size += len(text) + 14
    flush()
    return lines


# --------------------------------------------------------------------------- the store


def _digest(data: bytes | None) -> str:
    return "" if data is None else hashlib.sha256(data).hexdigest()


def _signature(path: Path) -> tuple[int, int, int] | None:
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_size, st.st_mtime_ns


class LabelStore:
    """A label file, its journal replayed, and (once :meth:`lock` is called) its lock.

    Opening reads the file and replays the journal without writing anything (any reader may
    do that, also beside a labeler). :meth:`lock` takes the writer's lock, reads again under
    it, and folds a journal left by a crash into the file (reporting what it healed in
    ``notices``). :meth:`commit` journals edits; :meth:`save` writes the file atomically,
    refusing when the file changed on disk since this store read it.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        size_wh: tuple[int, int] | None = None,
        lock: bool = False,
        set_aside: bool = False,
    ) -> None:
        self.path = Path(path)
        #: With the lock: rows of the file the reader refuses go to a side file
        #: (:func:`bad_rows_path`) and the file is written without them (a notice says so).
        self.set_aside = set_aside
        self.set_aside_to: Path | None = None
        self.size_wh = size_wh
        self.journal = journal_path(self.path)
        self.notices: list[str] = []
        self.recovered = 0
        self._fd: int | None = None
        self.locked = False
        folder = self.path.parent if str(self.path.parent) else Path(".")
        if not folder.is_dir():
            raise LabelFileError(f"{self.path}: the folder {folder} does not exist")
        if lock:
            self.lock()
        else:
            self._load()

    # ------------------------------------------------------------------ reading

    def _load(self) -> JournalScan:
        self._disk = _signature(self.path)  # before reading: a change meanwhile is seen later
        self._raw: bytes | None = None  # the file as read or written (no BOM), to splice
        if self._disk is not None:
            text = read_text_file(self.path, "label file")
            try:
                self.labels = parse_labels(text, str(self.path), self.size_wh)
            except BadRowsError:
                if not (self.set_aside and self._fd is not None):
                    raise
                bad: list[BadRow] = []
                self.labels = parse_labels(text, str(self.path), self.size_wh, bad)
                self._write_aside(text, bad)
            else:
                self._raw = text.encode("utf-8")
            self._digest = _digest(self._raw or text.encode("utf-8"))
        else:
            self.labels = Labels()
            self._digest = _digest(None)
        self._written()
        scan = JournalScan()
        try:
            data = self.journal.read_bytes()
        except FileNotFoundError:
            data = b""
        except OSError as e:
            raise LabelFileError(f"{self.journal}: cannot read ({e.strerror or e})") from None
        if data:
            scan = scan_journal(data, self.size_wh)
            for entry in scan.entries:
                self.labels.update(entry.frames, entry.decided)
        self.recovered = len(scan.entries)
        self.notices = self._describe(scan)
        # What the file on disk holds (a journal replayed over it is not on disk yet).
        self._on_disk = self.labels.state() if not scan.entries else None
        return scan

    def _write_aside(self, text: str, bad: list[BadRow]) -> None:
        """The refused rows, whole, into a new side file (fsynced before the label file is
        rewritten without them): columns ``file_line,why`` then the row's own fields."""
        side = bad_rows_path(self.path)
        header = next(csv.reader(io.StringIO(text, newline=None)), [])
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(["file_line", "why", *header])
        for row in sorted(bad, key=lambda r: r.line):
            w.writerow([row.line, row.reason, *row.fields])
        try:
            with open(side, "x", encoding="utf-8", newline="") as fh:
                fh.write(out.getvalue())
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as e:
            raise LabelFileError(
                f"{side}: cannot write the side file for the bad rows ({e.strerror or e}); "
                f"{self.path} is unchanged"
            ) from None
        fsync_dir(side.parent)
        self.set_aside_to = side
        first = sorted(bad, key=lambda r: r.line)[0]
        self._aside_notice = (
            f"{self.path.name}: {len(bad)} bad row(s) set aside in {side.name} (line "
            f"{first.line}: {first.reason}); the file now holds the rest"
        )

    def _describe(self, scan: JournalScan) -> list[str]:
        out = []
        if self.set_aside_to is not None:
            out.append(self._aside_notice)
        if scan.base is not None and scan.entries and scan.base != self._digest:
            out.append(
                f"{self.path} changed on disk after its journal was written; the journal's "
                f"{len(scan.entries)} edit(s) were applied over the file as it is now"
            )
        if scan.bad:
            lines = ", ".join(str(n) for n, _, _ in scan.bad[:5])
            first = scan.bad[0][2]
            out.append(
                f"{self.journal}: skipped {len(scan.bad)} bad line(s) (line {lines}: {first}); "
                f"kept in {rejected_path(self.path).name}"
            )
        if scan.torn_at is not None:
            out.append(
                f"{self.journal}: dropped a torn last line (an edit cut off by a crash before "
                "it was committed)"
            )
        return out

    # ------------------------------------------------------------------ the lock

    def lock(self) -> None:
        """Take the writer's lock (refused, naming the holder, when another has it), read
        the file and journal again under it, and fold what a crash left into the file."""
        if self.locked:
            return
        self._fd = lock_file(self.journal, what=self.path)
        self.locked = True
        try:
            scan = self._load()
            if scan.bad:
                with open(rejected_path(self.path), "ab") as fh:
                    for _, raw, _ in scan.bad:
                        fh.write(raw + b"\n")
                    fh.flush()
                    os.fsync(fh.fileno())
            healed = scan.entries or scan.bad or scan.torn_at is not None
            if healed or scan.base is not None or self.set_aside_to is not None:
                self.save()  # the journal's edits into the file; the journal starts empty
        except BaseException:
            self.close()  # an empty journal (made just now to lock) goes; a full one stays
            raise

    def commit(
        self,
        edits: Mapping[int, FrameLabel | None],
        decided: Mapping[int, str | None] | None = None,
    ) -> None:
        """Apply ``edits`` (frame -> label, None to clear) and, in a consensus file,
        ``decided`` (frame -> how it was decided, None: undecided), and make them durable
        (journal line fsynced before returning). Takes the lock first if this store has not."""
        if not edits and not decided:
            return
        if not self.locked:
            self.lock()
        assert self._fd is not None
        lines = []
        if os.fstat(self._fd).st_size == 0:
            lines.append(json.dumps({"base": self._digest}))
        lines += journal_lines(edits, decided or {})
        data = memoryview(("\n".join(lines) + "\n").encode("utf-8"))
        while data:
            data = data[os.write(self._fd, data) :]
        os.fsync(self._fd)
        self.labels.update(edits, decided)

    def changed_on_disk(self) -> bool:
        """True when the label file is not the one this store read or last wrote."""
        return _signature(self.path) != self._disk

    def save(self) -> None:
        """Write the label file atomically, then empty the journal it now contains.

        Refused (:class:`LabelFileChangedError`, the journal kept) when the file changed on
        disk since this store read it: the next opening applies the journal over the new file.
        Needs the lock (``lock=True`` or :meth:`lock`, which reads the file again: taking it
        here would drop changes made to ``labels`` since).
        """
        if not self.locked:
            raise RuntimeError(f"{self.path}: save() needs the writer's lock; call lock() first")
        unchanged = self._disk is not None and self._on_disk == self.labels.state()
        # No file and nothing labeled (a video opened and left): no file of a header alone.
        nothing = self._disk is None and not len(self.labels) and not self.labels.with_decided
        if (unchanged or nothing) and not self.changed_on_disk() and self.set_aside_to is None:
            # Nothing to write (opened, looked at, quit: an hour's file is not rewritten, and
            # a video never labeled gets no file).
            assert self._fd is not None
            if os.fstat(self._fd).st_size:
                os.ftruncate(self._fd, 0)
                os.fsync(self._fd)
            return
        if self.changed_on_disk():
            raise LabelFileChangedError(
                f"{self.path}: changed on disk while open here (not by tuilabel); not "
                f"overwritten: this session's edits are kept in {self.journal.name} and are "
                "applied over the new file when it is opened again"
            )
        data = self._spliced()
        if data is None:
            text = checked_text(self.labels, self.size_wh)
            if text is None:  # what we write, we read back: never a file our reader refuses
                raise LabelFileError(
                    f"{self.path}: not written, it would hold rows the reader refuses ("
                    + "; ".join(unreadable_rows(self.labels, self.size_wh))
                    + "); the file on disk is unchanged"
                )
            data = text.encode("utf-8")
        atomic_write_text(self.path, data)
        self._disk = _signature(self.path)
        self._digest = _digest(data)
        self._raw = data
        self._written()
        self._on_disk = self.labels.state()
        assert self._fd is not None
        os.ftruncate(self._fd, 0)
        os.fsync(self._fd)

    def _written(self) -> None:
        """The labels as the file on disk holds them now (frame by frame, for splicing)."""
        self._disk_frames = dict(self.labels.frames)
        self._disk_decided = dict(self.labels.decided)
        self._spans: FrameSpans | None = None

    def _spliced(self) -> bytes | None:
        """The new file as the old one with the changed frames' rows replaced (a big file
        with a few frames changed), or None: write it whole."""
        if self._raw is None or len(self._raw) < SPLICE_MIN_BYTES or self.set_aside_to:
            return None
        changed = changed_frames(self._disk_frames, self._disk_decided, self.labels)
        if len(changed) > len(self.labels.frames) // 4:
            return None
        if self._spans is None:
            self._spans = frame_spans(self._raw)
        if self._spans is None:
            return None
        return splice(self._raw, self._spans, self.labels, changed, self.size_wh)

    def close(self) -> None:
        """Release the lock; an empty journal is removed first (while still locked)."""
        if self._fd is not None and self.locked and os.fstat(self._fd).st_size == 0:
            self.journal.unlink(missing_ok=True)
            fsync_dir(self.path.parent if str(self.path.parent) else Path("."))
        self.close_journal()

    def close_journal(self) -> None:
        """Release the lock and leave the journal as it is (a crash does the same)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self.locked = False


def load_labels(
    path: str | os.PathLike[str], size_wh: tuple[int, int] | None = None
) -> tuple[Labels, list[str]]:
    """A label file as its writers see it now (the journal replayed, nothing written), and
    notes for the user (healed journal lines; a labeler holding it open)."""
    store = LabelStore(path, size_wh)
    notes = list(store.notices)
    if store.recovered:
        notes.append(f"{store.path}: includes {store.recovered} journaled edit(s) not yet saved")
    return store.labels, notes
