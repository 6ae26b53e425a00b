"""The labeling session: everything the labeler's keys do, with no UI in it.

The screen owns a :class:`Session` and calls its methods; the session edits labels through a
:class:`~tuilabel.core.labels.LabelStore` (every edit journaled before the call returns),
keeps undo/redo, the cursor and the grabbed point, the tracking stops the ``n``/``N`` keys
visit, and the active labeling time. Slow work (tracking, the backward blend) is asked for
with a request and applied with the result, so that the UI can run it in a worker.
"""

from __future__ import annotations

import getpass
import re
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..core.errors import FrameSourceError, TuilabelError
from ..core.frames import FrameSource, VideoInfo
from ..core.geometry import PathShape, extend_line, nearest_segment
from ..core.labels import EMPTY_PATH, MAX_POINTS, FrameLabel, Labels, PathLabel, copy_previous
from ..core.lk import TrackConfig
from ..core.schema import (
    ISSUES,
    TWO_PATHS,
    SchemaRow,
    find_row,
    read_schema,
    schema_path,
    update_schema,
)
from ..core.store import LabelStore
from ..core.track import BlendResult, StopEvent, TrackGeometry, TrackRun

ANNOTATOR_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


MAX_PATHS = 8  # paths one labeler frame holds (each has its own colour)


def default_annotator() -> str:
    try:
        name = getpass.getuser()
    except (KeyError, OSError):
        name = "annotator"
    name = re.sub(r"[^A-Za-z0-9._-]", "_", name) or "annotator"
    return name if ANNOTATOR_RE.match(name) else "annotator"


def check_annotator(name: str) -> str:
    if not ANNOTATOR_RE.match(name):
        raise TuilabelError(
            f"annotator {name!r}: use letters, digits, '.', '_' or '-' (it is part of a file name)"
        )
    return name


def resume_frame(labeled: Iterable[int], count: int) -> int:
    """Where a video opens again: the last labeled frame before its first unlabeled one,
    where the labeling stopped (a person labeling a long walk in sittings opened it on its
    first frame, to find where they were by hand); the first labeled frame where every
    frame from it to the end is labeled (a video done: from its start)."""
    done = set(labeled)
    first = min(done)
    return next((f for f in sorted(done) if f + 1 < count and f + 1 not in done), first)


#: The name in a consensus file's (``tuilabel adjudicate``): no annotator's.
CONSENSUS_NAME = "consensus"


def default_label_path(video: Path, annotator: str) -> Path:
    """``<folder>/<video stem>.<annotator>.labels.csv``, beside the video (or image folder)."""
    video = Path(video)
    stem = video.name if video.is_dir() else video.stem
    return video.parent / f"{stem}.{annotator}.labels.csv"


def label_stem(video: Path) -> str:
    """What a video's label files begin with: its name less the suffix (an image folder's
    whole name)."""
    return default_label_path(video, "_").name.removesuffix("._.labels.csv")


def files_by_annotator(
    names: Iterable[str], stem: str, longer: Iterable[str] = ()
) -> dict[str, str]:
    """The label files among ``names`` (a folder's file names) that the labeler names for
    the video of label stem ``stem``, by annotator: ``walk.alice.labels.csv`` is alice's.
    One that begins with the longer stem of another video beside it (``longer``:
    ``walk.v2.alice.labels.csv`` where ``walk.v2.mp4`` is) is that video's; a name whose
    middle is no annotator's name (``walk.labels.csv``) is nobody's."""
    head, tail = stem + ".", ".labels.csv"
    theirs = [t + "." for t in longer if t.startswith(head)]
    out: dict[str, str] = {}
    for name in names:
        if not (name.startswith(head) and name.endswith(tail)) or len(name) <= len(head + tail):
            continue
        if any(name.startswith(t) for t in theirs):
            continue
        who = name[len(head) : -len(tail)]
        if ANNOTATOR_RE.match(who):
            out[who] = name
    return dict(sorted(out.items()))


@dataclass
class Settings:
    """Labeler settings (the ``[settings]`` table of the config file)."""

    track_frames: int = 30
    skip_frames: int = 10
    idle_seconds: float = 60.0
    blend: bool = True
    max_width: float | None = None  # source px; None: the thesis's 300 at 1280 wide, scaled
    width_step: float = 25.0  # source px per [ or ] press
    truecolor: bool = False
    #: Sixel: the frame is sent again with its own (finer) palette once it has been still
    #: this long; 0: never (the fixed palette only, ~2.7x fewer bytes: slow links).
    fine_palette_seconds: float = 0.4
    #: Playback ('p') and review ('r') speed, times the video's frame rate ('-' / '=').
    playback_speed: float = 1.0
    #: 't' plays back what it tracked as soon as it is done, as 'r' would ('p' stops it;
    #: any other key stops it and acts on the frame it stopped at). On by default: the
    #: review is what a person checks a track by, and starting it costs no key (on the real
    #: walks the simulated person is 0.274 s a frame with this and stop_rewind off, 0.232
    #: with both on; bench/effort.py).
    review_after_track: bool = True
    #: Seconds of playback 'p' goes back when it stops a playback or a review: the time a
    #: person takes to see and press (transcription tools' "auto backstep"), so that the
    #: view lands near the frame that made them stop. The default is a simple reaction,
    #: 0.24 s (the Model Human Processor's): 7 frames at 1x on a 30 fps video, 14 at 2x.
    #: 0: off (stops where it is).
    stop_rewind: float = 0.24
    #: When the review after 't' plays to the run's end by itself (no key pressed: nothing
    #: drifted), tracking goes on: the next N frames are tracked and reviewed in turn, with
    #: no key, until a key stops a review, esc cancels a track, or a track stops (a
    #: keyframe ahead, the video's end, a point lost). False: 't' again each time.
    keep_tracking: bool = True


#: The playback speeds '-' and '=' step through.
SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)


class ActiveTimer:
    """Active labeling time: the gaps between ticks (a key pressed, a frame played back, a
    track done) count unless longer than ``idle``."""

    def __init__(
        self, idle: float = 60.0, start: float = 0.0, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.idle = idle
        self.total = start
        self.clock = clock
        self._last: float | None = None

    def tick(self) -> None:
        now = self.clock()
        if self._last is not None and now - self._last <= self.idle:
            self.total += now - self._last
        self._last = now


class SharedFrames(FrameSource):
    """A frame source shared by the UI and worker threads (reads are serialised, and so is
    the close: the decoder is not closed under a read, and a read after it is refused)."""

    def __init__(self, inner: FrameSource) -> None:
        self.inner = inner
        self.path = inner.path
        self.info: VideoInfo = inner.info
        self.cache = inner.cache
        self.bad_frames = inner.bad_frames
        self._lock = threading.Lock()
        self._closed = False

    def read(self, idx: int) -> np.ndarray:
        with self._lock:
            return self._open().read(idx)

    def gray(self, idx: int) -> np.ndarray:
        with self._lock:
            return self._open().gray(idx)

    def gray_reduced(self, idx: int, level: int) -> np.ndarray:
        with self._lock:
            return self._open().gray_reduced(idx, level)

    def _open(self) -> FrameSource:
        if self._closed:  # (a worker still reading ahead of a video left: it stops)
            raise FrameSourceError(f"{self.path}: closed (the video was left)")
        return self.inner

    def close(self) -> None:
        """After the read in progress, if any: the labeler leaving a video closed PyAV's
        container while the worker reading ahead decoded from it, and the process died
        (a segmentation fault, seen once in a run of the suite)."""
        with self._lock:
            self._closed = True
            self.inner.close()


@dataclass
class UndoStep:
    what: str
    changes: dict[int, tuple[FrameLabel | None, FrameLabel | None]]
    merge_key: object = None  # consecutive steps with the same key merge (point drags)
    #: A consensus file: how the frames were decided, before and after.
    decided: dict[int, tuple[str | None, str | None]] = field(default_factory=dict)

    def before(self) -> tuple[dict[int, FrameLabel | None], dict[int, str | None]]:
        return (
            {f: b for f, (b, _) in self.changes.items()},
            {f: b for f, (b, _) in self.decided.items()},
        )

    def after(self) -> tuple[dict[int, FrameLabel | None], dict[int, str | None]]:
        return (
            {f: a for f, (_, a) in self.changes.items()},
            {f: a for f, (_, a) in self.decided.items()},
        )


@dataclass
class TrackRequest:
    start: int
    label: FrameLabel
    n_frames: int
    stop_at: list[int]
    velocity: dict | None = None


@dataclass
class Session:
    source: FrameSource
    store: LabelStore
    annotator: str
    video_name: str
    schema_file: Path
    settings: Settings = field(default_factory=Settings)
    config: TrackConfig = field(default_factory=TrackConfig.robust)
    #: How the screen names the video: its path below the project's folder, which tells two
    #: cards' GX010001.MP4 apart ("": ``video_name``, the schema's name for it).
    title: str = ""

    def __post_init__(self) -> None:
        w, h = self.source.info.size_wh
        self.frame = 0
        self.cursor = np.array([w / 2.0, h * 0.8])
        self.grabbed: int | None = None
        self.path_idx = 0
        self.undo_stack: list[UndoStep] = []
        self.redo_stack: list[UndoStep] = []
        self.stops: dict[int, StopEvent] = {}
        self.pending_blend: int | None = None
        self.last_message = ""
        rows = read_schema(self.schema_file)
        row = find_row(rows, self.annotator, self.video_name)
        self.schema_row = row or SchemaRow(
            self.annotator, self.video_name, self.source.info.frame_count
        )
        #: The schema has this video's row (else it gets one once there is something to
        #: keep: a labeled frame, an issue or a note).
        self._row_kept = row is not None
        # The issue two_paths is ticked for the annotator when a frame holds two paths: on a
        # video's first opening if its labels have one (an import), and when an edit makes
        # the first one. Unticked by them, it stays so (it is their call, not ours).
        several = self.labels.first_with_several_paths()
        self._several_paths_seen = several is not None
        if several is not None and row is None:
            self.schema_row = self.schema_row.with_issue(TWO_PATHS, True)
        self.timer = ActiveTimer(self.settings.idle_seconds, self.schema_row.active_seconds)
        #: Keys pressed in this video, over all sessions (the schema's ``keys``).
        self.keys_pressed = self.schema_row.keys or 0
        self.shape = PathShape.for_size((w, h), max_width=self.settings.max_width)
        self.geom = TrackGeometry.for_size((w, h), config=self.config)
        self.last_velocity: tuple[int, dict] | None = None
        self.last_run: tuple[int, int] | None = None  # (start, last frame) of the last 't'
        #: The last track ran its N frames with nothing stopping it or any of its paths.
        self.last_run_clean = False
        #: Frame hints (core.hints), once the background pass is done: frame -> flags.
        self.hints: dict[int, tuple[str, ...]] = {}
        self.suggested: tuple[str, ...] = ()  # issues the frames suggest for this video
        self.suggestions_reviewed = False  # the issues panel was closed since they came
        self.frame = self.opening_frame()

    def opening_frame(self) -> int:
        """The frame the session opens on: where the labeling stopped (said), or the
        first labeled frame of a video labeled to the end (0 of one not labeled yet)."""
        if not self.labels.frames:
            return 0
        frame = resume_frame(self.labels.frames, self.info.frame_count)
        if frame > min(self.labels.frames):
            self.last_message = (
                f"on frame {frame}, the last labeled before the first unlabeled: t tracks on "
                "(g 0: the start)"
            )
        return frame

    # ------------------------------------------------------------------ state

    @property
    def labels(self) -> Labels:
        return self.store.labels

    @property
    def info(self) -> VideoInfo:
        return self.source.info

    def current(self) -> FrameLabel | None:
        return self.labels.get(self.frame)

    def current_path(self) -> PathLabel | None:
        lab = self.current()
        if lab is None or self.path_idx >= len(lab.paths):
            return None
        return lab.paths[self.path_idx]

    def labeled_fraction(self) -> float:
        return len(self.labels) / max(1, self.info.frame_count)

    def reference_layers(self) -> list:
        """Other annotators' paths drawn under this frame's (the adjudicator's A and B);
        none when labeling."""
        return []

    def mode_fields(self) -> list[tuple[int, str]]:
        """What the status line says first about this kind of session, as its ``(rank,
        words)`` fields (see :func:`~.widgets.fit_fields`); nothing here."""
        return []

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        """(colour, words) for the side panel: what the colours of the other layers are."""
        return []

    # ------------------------------------------------------------------ edits

    def _decisions(self, changes: dict[int, FrameLabel | None]) -> dict[int, str | None]:
        """A consensus file's frames an edit changes are decided ``edited`` (as any edit
        of one, in the labeler or the adjudicator); other label files have no decisions."""
        if not self.labels.with_decided:
            return {}
        return {f: "edited" for f, lab in changes.items() if lab is not None}

    def _apply(
        self,
        changes: dict[int, FrameLabel | None],
        what: str,
        merge_key: object = None,
        decided: dict[int, str | None] | None = None,
    ) -> None:
        """Commit ``changes`` (journaled before returning) as one undoable step; in a
        consensus file with the frames' decisions (``decided``, else :meth:`_decisions`)."""
        if not changes:
            return
        if decided is None:
            decided = self._decisions(changes)
        before = {f: self.labels.get(f) for f in changes}
        was = {f: self.labels.decided.get(f) for f in decided}
        self.store.commit(changes, decided)
        if not self._several_paths_seen:
            several = [f for f, lab in changes.items() if lab is not None and len(lab.drawn) >= 2]
            if several:
                self._several_paths_seen = True
                if TWO_PATHS not in self.schema_row.issues:
                    self.schema_row = self.schema_row.with_issue(TWO_PATHS, True)
                    self.last_message = (
                        f"frame {min(several)} has two paths: issue {TWO_PATHS} ticked "
                        "(the issues panel unticks it)"
                    )
        step = UndoStep(
            what,
            {f: (before[f], changes[f]) for f in changes},
            merge_key,
            {f: (was[f], self.labels.decided.get(f)) for f in decided},
        )
        top = self.undo_stack[-1] if self.undo_stack else None
        if merge_key is not None and top is not None and top.merge_key == merge_key:
            for f, (_, after) in step.changes.items():
                old_before = top.changes[f][0] if f in top.changes else before[f]
                top.changes[f] = (old_before, after)
            for f, (_, after) in step.decided.items():
                old_before = top.decided[f][0] if f in top.decided else was[f]
                top.decided[f] = (old_before, after)
        else:
            self.undo_stack.append(step)
        self.redo_stack.clear()

    def _edit_path(self, new: PathLabel | None, what: str, merge_key: object = None) -> None:
        lab = self.current()
        paths = list(lab.paths) if lab else []
        while len(paths) <= self.path_idx:
            paths.append(EMPTY_PATH)
        if new is None or len(new) == 0:
            paths[self.path_idx] = EMPTY_PATH
        else:
            paths[self.path_idx] = replace(new, source="manual")
        self._set_paths(paths, what, merge_key)

    def _set_paths(self, paths: list[PathLabel], what: str, merge_key: object = None) -> None:
        """Commit this frame's paths: each in its place (path numbers are identities across
        frames, so an emptied path keeps its place while one after it has points)."""
        label = FrameLabel.placed(paths)
        self._apply({self.frame: label}, what, merge_key)
        self.pending_blend = self.frame if label is not None else None

    # ------------------------------------------------------------------ several paths

    def path_numbers(self) -> list[int]:
        """The paths with points on this frame (their numbers)."""
        lab = self.current()
        return list(lab.drawn) if lab else []

    def new_path(self, reach: float = 0.0) -> bool:
        """Start a new path on this frame, its first point at the cursor (on the bottom row
        if within ``reach`` of it, see :meth:`add_point`). It takes a number no frame has
        used, so it is not mistaken for another path tracked elsewhere."""
        used = max((len(f.paths) for f in self.labels.frames.values()), default=0)
        if used >= MAX_PATHS:
            self.last_message = f"at most {MAX_PATHS} paths"
            return False
        self.path_idx = used
        self.grabbed = None
        self.add_point(reach)
        self.last_message = f"path {self.path_idx} started (s switches paths)"
        return True

    def switch_path(self, step: int = 1) -> bool:
        """Make the next (or previous) path of this frame the active one."""
        have = self.path_numbers()
        if not have or have == [self.path_idx]:
            self.last_message = "no other path on this frame (+ starts one)"
            return False
        later = [i for i in have if (i - self.path_idx) * step > 0]
        self.path_idx = (min(later) if step > 0 else max(later)) if later else (
            have[0] if step > 0 else have[-1]
        )  # fmt: skip
        self.grabbed = None
        self.last_message = f"path {self.path_idx} active"
        return True

    def delete_path(self) -> bool:
        """Delete the active path from this frame (its points elsewhere stay)."""
        lab = self.current()
        if lab is None or self.path_idx >= len(lab.paths) or len(lab.paths[self.path_idx]) == 0:
            self.last_message = "no active path on this frame to delete"
            return False
        gone = self.path_idx
        # An edit of the frame, as any: the paths left are the person's now (a keyframe).
        paths = [replace(p, source="manual") if len(p) else p for p in lab.paths]
        paths[gone] = EMPTY_PATH
        self._set_paths(paths, f"delete path {gone}")
        rest = self.path_numbers()
        self.path_idx = rest[0] if rest else 0
        self.grabbed = None
        self.last_message = f"path {gone} deleted on this frame (u undoes)"
        return True

    def _new_point_id(self, ids) -> int:
        """An id no frame of this path has used (a reused one would mix points in blends)."""
        return max(self.labels.next_point_id(self.path_idx), max(ids, default=-1) + 1)

    def add_point(self, reach: float = 0.0) -> bool:
        """Add a point at the cursor, at the active path's far end. A path's first point
        within ``reach`` px of the bottom row (a cell, as finely as the person points) goes
        on it: a path starts there, and one that starts above it is a distant path, whose
        polygon starts at its first point and whose tracking holds no point on the bottom
        row."""
        path = self.current_path()
        pts = list(path.points) if path else []
        ids = list(path.ids) if path else []
        if len(pts) >= MAX_POINTS:
            self.last_message = f"a path has at most {MAX_POINTS} points"
            return False
        if not pts:
            self.cursor = self._onto_bottom(self.cursor, reach)
        pts.append((float(self.cursor[0]), float(self.cursor[1])))
        pid = self._new_point_id(ids)
        ids.append(pid)
        self._edit_path(
            PathLabel(tuple(pts), tuple(ids), "manual", path.width if path else None), "add point"
        )
        self.grabbed = None
        return True

    def extend_point(self) -> bool:
        """Append a point where the line probably goes next (:func:`extend_line`) and grab
        it, so the arrows adjust it; on an empty frame, start on the bottom row below the
        cursor."""
        path = self.current_path()
        pts = list(path.points) if path else []
        if len(pts) >= MAX_POINTS:
            self.last_message = f"a path has at most {MAX_POINTS} points"
            return False
        if pts:
            nxt = extend_line(np.array(pts), self.shape)
            if nxt is None:
                self.last_message = "the path already reaches the horizon"
                return False
        else:
            nxt = np.array([self.cursor[0], self.info.size_wh[1] - 1.0])
        self.cursor = np.array(nxt, float)
        self.add_point()
        self.grabbed = len(pts)
        return True

    def insert_point(self) -> bool:
        """Insert a point midway along the segment after the grabbed point (nothing grabbed:
        the segment nearest the cursor) and grab it, so the arrows adjust it."""
        path = self.current_path()
        if path is None or len(path) < 2:
            self.last_message = "a path needs two points to insert one between them"
            return False
        if len(path) >= MAX_POINTS:
            self.last_message = f"a path has at most {MAX_POINTS} points"
            return False
        xy = path.xy
        if self.grabbed is not None and self.grabbed < len(path) - 1:
            i = self.grabbed
        elif self.grabbed is not None:
            i = len(path) - 2  # the last point: the segment before it
        else:
            i = nearest_segment(xy, self.cursor)
        mid = (xy[i] + xy[i + 1]) / 2
        pid = self._new_point_id(path.ids)
        pts = path.points[: i + 1] + ((float(mid[0]), float(mid[1])),) + path.points[i + 1 :]
        ids = path.ids[: i + 1] + (pid,) + path.ids[i + 1 :]
        self._edit_path(PathLabel(pts, ids, "manual", path.width), "insert point")
        self.cursor = mid
        self.grabbed = i + 1
        return True

    def grab(self, step: int) -> None:
        path = self.current_path()
        if path is None or len(path) == 0:
            self.grabbed = None
            self.last_message = "no points to grab on this frame"
            return
        if self.grabbed is None:
            self.grabbed = 0 if step > 0 else len(path) - 1
        else:
            self.grabbed = (self.grabbed + step) % len(path)
        self.cursor = np.array(path.points[self.grabbed], float)

    def release(self) -> None:
        self.grabbed = None

    def move(self, dx: float, dy: float) -> None:
        self.cursor = self._inside(self.cursor + (dx, dy))
        path = self.current_path()
        if self.grabbed is None or path is None or self.grabbed >= len(path):
            return
        pts = list(path.points)
        pts[self.grabbed] = (float(self.cursor[0]), float(self.cursor[1]))
        self._edit_path(
            replace(path, points=tuple(pts)),
            "move point",
            merge_key=("move", self.frame, self.path_idx, path.ids[self.grabbed]),
        )

    # ------------------------------------------------------------------ the mouse

    def click(self, xy, reach: float) -> str:
        """A mouse click at source pixel ``xy``: on a point of this frame (the nearest within
        ``reach`` px, of any path: its path becomes the active one), that point is grabbed;
        elsewhere a point is added there at the active path's far end (as ``space`` with the
        cursor there), and grabbed, so that a drag or the arrows adjust it. Returns "grab",
        "add", or "" when nothing could be done (the message says why)."""
        xy = self._inside(xy)
        near = self.point_near(xy, reach)
        if near is not None:
            self.path_idx, self.grabbed = near
            self.cursor = np.array(self.current_path().points[self.grabbed], float)
            self.last_message = f"point {self.grabbed} grabbed (drag, or the arrows, move it)"
            return "grab"
        self.cursor = self._onto_bottom(xy, reach)
        if not self.add_point():
            return ""
        self.grabbed = len(self.current_path()) - 1
        return "add"

    def drag(self, xy, reach: float = 0.0) -> bool:
        """The mouse moved to source pixel ``xy`` with its button held: the grabbed point and
        the cursor go there (one undo step however long the drag, as with the arrows); within
        ``reach`` px of the bottom row, onto it, as a click."""
        if self.grabbed is None:
            return False
        self.move(*(self._onto_bottom(xy, reach) - self.cursor))
        return True

    def point_near(self, xy, reach: float) -> tuple[int, int] | None:
        """(path, point) of this frame's point nearest source pixel ``xy``, if within
        ``reach`` px (the active path's on a tie)."""
        lab = self.current()
        best = None
        for p, path in (lab.drawn if lab is not None else {}).items():
            d = np.linalg.norm(path.xy - np.asarray(xy, float), axis=1)
            i = int(np.argmin(d))
            key = (float(d[i]), p != self.path_idx)
            if d[i] <= reach and (best is None or key < best[0]):
                best = (key, (p, i))
        return None if best is None else best[1]

    def _inside(self, xy) -> np.ndarray:
        w, h = self.info.size_wh
        return np.clip(np.asarray(xy, float), (0, 0), (w - 1, h - 1))

    def _onto_bottom(self, xy, reach: float) -> np.ndarray:
        """``xy`` inside the frame, and on the bottom row if less than ``reach`` px above it:
        a pointer (or a cursor) in the frame's lowest cell means the bottom, which the middle
        of that cell is not."""
        xy = self._inside(xy)
        bottom = self.info.size_wh[1] - 1.0
        if bottom - xy[1] < reach:
            xy[1] = bottom
        return xy

    def shift_line(self, dx: float) -> bool:
        """Move the active line across by ``dx`` source px: the whole line, or, with a
        point grabbed, that point and every point after it (a drifted far end); each point
        is kept inside the frame. The cursor stays on the grabbed point."""
        path = self.current_path()
        if path is None or len(path) == 0:
            self.last_message = "no line on this frame to shift"
            return False
        grabbed = self.grabbed if self.grabbed is not None and self.grabbed < len(path) else None
        start = grabbed or 0
        w = self.info.size_wh[0]
        pts = path.points[:start] + tuple(
            (float(np.clip(x + dx, 0, w - 1)), y) for x, y in path.points[start:]
        )
        self._edit_path(
            replace(path, points=pts),
            "shift line" if start == 0 else f"shift line from point {start}",
            merge_key=("shift", self.frame, self.path_idx, start),
        )
        if grabbed is not None:
            self.cursor = np.array(pts[grabbed], float)
        return True

    def change_speed(self, step: int) -> float:
        """The next slower (-1) or faster (1) playback speed of :data:`SPEEDS`."""
        now = self.settings.playback_speed
        if step > 0:
            faster = [v for v in SPEEDS if v > now + 1e-9]
            new = faster[0] if faster else SPEEDS[-1]
        else:
            slower = [v for v in SPEEDS if v < now - 1e-9]
            new = slower[-1] if slower else SPEEDS[0]
        self.settings.playback_speed = new
        self.last_message = f"playback {speed_words(new)}"
        return new

    def delete_point(self) -> None:
        path = self.current_path()
        if path is None or len(path) == 0:
            self.last_message = "no point to delete"
            return
        i = self.grabbed if self.grabbed is not None else len(path) - 1
        pts = path.points[:i] + path.points[i + 1 :]
        ids = path.ids[:i] + path.ids[i + 1 :]
        self._edit_path(PathLabel(pts, ids, "manual", path.width), "delete point")
        self.grabbed = None

    def copy_previous(self) -> bool:
        copied = copy_previous(self.labels, self.frame)
        if copied is None:
            self.last_message = "no labeled frame before this one to copy"
            return False
        self._apply({self.frame: copied}, "copy points")
        self.pending_blend = self.frame
        return True

    def change_width(self, sign: int) -> None:
        """Narrower or wider: the active path's own width on this frame (it goes on with the
        path when tracked) when the frame has several paths or this one has its own width;
        else the width every path is drawn with."""
        path = self.current_path()
        if path is not None and len(path) and (len(self.path_numbers()) > 1 or path.width):
            w = max(10.0, (path.width or self.shape.max_width) + sign * self.settings.width_step)
            lab = self.current()
            paths = list(lab.paths)
            paths[self.path_idx] = replace(path, width=w, source="manual")
            self._set_paths(paths, f"path {self.path_idx} width", ("width", self.frame))
            self.last_message = f"path {self.path_idx} width {w:.0f}"
            return
        w = max(10.0, self.shape.max_width + sign * self.settings.width_step)
        self.shape = replace(self.shape, max_width=w)
        self.settings.max_width = w

    def undo(self) -> bool:
        if not self.undo_stack:
            self.last_message = "nothing to undo"
            return False
        step = self.undo_stack.pop()
        self.store.commit(*step.before())
        self.redo_stack.append(step)
        self.grabbed = None
        self.last_message = f"undid: {step.what}"
        return True

    def redo(self) -> bool:
        if not self.redo_stack:
            self.last_message = "nothing to redo"
            return False
        step = self.redo_stack.pop()
        self.store.commit(*step.after())
        self.undo_stack.append(step)
        self.last_message = f"redid: {step.what}"
        return True

    # ------------------------------------------------------------------ navigation

    def goto(self, f: int) -> None:
        f = int(np.clip(f, 0, self.info.frame_count - 1))
        if f != self.frame:
            self.grabbed = None
        self.frame = f

    def attention_frames(self) -> list[int]:
        """Frames needing a look: where tracking stopped, the first frame of each gap (an
        unlabeled frame right after a labeled one), and the first frame of each run of
        frames the hints flag (glare, motion blur, bright spots)."""
        labeled = self.labels.frames
        gaps = [f + 1 for f in labeled if f + 1 < self.info.frame_count and f + 1 not in labeled]
        flagged = [f for f, fl in self.hints.items() if fl and not self.hints.get(f - 1)]
        stops = {f for f in self.stops if f < self.info.frame_count}
        return sorted(set(gaps) | stops | set(flagged))

    def attention_reason(self, f: int) -> str:
        """Why frame ``f`` is an attention frame, in a few words."""
        why = []
        if f in self.stops:
            why.append("tracking stopped: " + self.stops[f].describe())
        if f not in self.labels and f - 1 in self.labels:
            why.append("unlabeled after a labeled frame")
        flags = self.hints.get(f, ())
        if flags:
            run = f
            while self.hints.get(run + 1):
                run += 1
            span = f" (frames {f}..{run})" if run > f else ""
            why.append(f"the frame shows {issue_names(flags)}{span}")
        return "; ".join(why)

    def set_hints(self, hints) -> None:
        """The background hints pass is done: flags by frame, and suggested issues."""
        from ..core.hints import suggested_issues

        self.hints = {h.frame: h.flags for h in hints if h.flags}
        self.suggested = tuple(suggested_issues(hints))
        if self.suggested and not self.last_message:  # the person's last action speaks first
            self.last_message = (
                f"the frames suggest: {issue_names(self.suggested)} (i reviews the issues)"
            )

    def issues_to_show(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(ticked, suggested) for the issues panel: the saved issues, and the frames'
        suggestions pre-ticked until the annotator has closed the panel once with them."""
        ticked = tuple(self.schema_row.issues)
        if self.suggested and not self.suggestions_reviewed and not ticked:
            ticked = tuple(k for k in ISSUES if k in self.suggested)
        return ticked, self.suggested

    def next_attention(self, direction: int) -> int | None:
        """The next (direction 1) or previous (-1) frame needing attention, or None."""
        frames = self.attention_frames()
        pick = (
            [f for f in frames if f > self.frame]
            if direction > 0
            else [f for f in frames if f < self.frame][::-1]
        )
        if not pick:
            self.last_message = "no frame needs attention " + (
                "ahead" if direction > 0 else "behind"
            )
            return None
        return pick[0]

    # ------------------------------------------------------------------ tracking

    def track_request(self) -> TrackRequest | None:
        lab = self.current()
        if lab is None or not any(len(p) for p in lab.paths):
            self.last_message = "no points on this frame to track"
            return None
        later = [k for k in self.labels.keyframes() if k > self.frame]
        velocity = None
        if self.last_velocity is not None and self.last_velocity[0] == self.frame:
            velocity = self.last_velocity[1]
        return TrackRequest(self.frame, lab, self.settings.track_frames, later, velocity)

    def apply_track(self, run: TrackRun) -> None:
        changes = {f: lab for f, lab in run.frames.items()}
        self._apply(changes, f"track {len(changes)} frames")
        for f in list(self.stops):
            if run.start < f <= run.start + self.settings.track_frames:
                del self.stops[f]
        for stop in run.path_stops:  # a path that ended while the others went on
            self.stops.setdefault(stop.frame, stop)
        if run.stop is not None and run.stop.reason not in ("cancelled", "end_of_video"):
            self.stops[run.stop.frame] = run.stop
            self.last_message = "tracking stopped: " + run.stop.describe()
        elif run.stop is not None and run.stop.reason == "cancelled":
            self.last_message = f"tracking cancelled after {len(changes)} frames"
        else:
            self.last_message = f"tracked {len(changes)} frames"
        if run.path_stops:
            self.last_message += "; " + "; ".join(
                "path ended at " + stop.describe() for stop in run.path_stops
            )
        kept_in = _kept_in_frame(run)
        if kept_in:
            self.last_message += f"; {kept_in}"
        if run.frames:
            self.goto(run.last_frame)
            self.last_velocity = (run.last_frame, run.velocity)
            self.last_run = (run.start, run.last_frame)
        self.last_run_clean = run.ran_through(self.settings.track_frames)

    def tracking_goes_on(self) -> bool:
        """Whether a review of the last track that played to its end by itself is followed
        by the next track (settings: keep_tracking): only after a clean run, from its end."""
        return (
            self.settings.keep_tracking
            and self.last_run_clean
            and self.last_run is not None
            and self.frame == self.last_run[1]
        )

    def take_blend(self) -> int | None:
        """The keyframe whose backward blend is due (edited, and now being left)."""
        k, self.pending_blend = self.pending_blend, None
        if k is None or not self.settings.blend or k not in self.labels:
            return None
        if not self.labels[k].is_keyframe or self.labels.previous_keyframe(k) is None:
            return None
        if k - self.labels.previous_keyframe(k) < 2:
            return None
        return k

    def apply_blend(self, res: BlendResult) -> None:
        if res.edits:
            self._apply(res.edits, f"blend {res.j}..{res.k}")
            self.last_message = f"blended frames {res.j + 1}..{res.k - 1}"
            if "by arc length" in res.how:
                self.last_message += " (a new line: blended as lines, by arc length)"
            if res.astray:
                f = max(f for f, _ in res.astray.values())
                self.last_message += (
                    f"; the backward track went astray at frame {f}: "
                    f"{res.j + 1}..{f} keep the forward track"
                )

    # ------------------------------------------------------------------ schema

    def toggle_issue(self, issue: str, on: bool) -> None:
        self.schema_row = self.schema_row.with_issue(issue, on)

    def set_notes(self, notes: str) -> None:
        self.schema_row = replace(self.schema_row, notes=notes.replace("\n", " ").strip())

    def save(self) -> None:
        """Write the label file (atomically) and this video's schema row."""
        self.store.save()
        self.save_schema()

    def save_schema(self) -> None:
        self.schema_row = replace(
            self.schema_row,
            frames=self.info.frame_count,
            labeled_frames=len(self.labels),
            keyframes=len(self.labels.keyframes()),
            active_seconds=round(self.timer.total, 1),
            keys=self.keys_pressed,
        )
        if not self._row_kept and self.schema_row.untouched:
            return  # a video opened and left: no row of seconds looked (Table 3.2 counts rows)
        update_schema(self.schema_file, self.schema_row)
        self._row_kept = True


def open_session(
    video: Path,
    source: FrameSource,
    annotator: str,
    label_path: Path,
    folder: Path,
    settings: Settings,
    config: TrackConfig | None = None,
    set_aside: bool = False,
) -> Session:
    """A session on ``video`` (already opened as ``source``), locking its label file
    ``label_path``, its schema row in ``folder``'s schema.csv (the app decides both: beside
    the video, or in ``--out``); with ``set_aside``, rows of the label file the reader
    refuses go to a side file first."""
    store = LabelStore(label_path, source.info.size_wh, lock=True, set_aside=set_aside)
    try:
        return Session(
            SharedFrames(source),
            store,
            annotator,
            Path(video).name,
            schema_path(folder),
            settings,
            config or TrackConfig.robust(),
        )
    except BaseException:  # a bad schema file: release the lock, leave no empty journal
        store.close()
        raise


def _kept_in_frame(run: TrackRun) -> str:
    """What the boundary rules did to keep a run's points in the frame, in a few words."""
    side = sum(1 for *_, reason in run.dropped if reason in ("side", "outside"))
    parts = []
    if side:
        parts.append(f"{side} point(s) left the frame by a side")
    if run.held:
        parts.append(f"the first point held at the side in {len(run.held)} frame(s)")
    return ", ".join(parts)


def issue_names(keys) -> str:
    """Schema issue keys in words for the status line: ``motion blur, glare``."""
    return ", ".join(ISSUES.get(k, k).lower() for k in keys)


def speed_words(speed: float) -> str:
    """A playback speed as the status line shows it: ``2x``, ``0.5x``."""
    return f"{speed:g}x"
