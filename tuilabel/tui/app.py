"""The labeler app: one factory shared by the command line and the tests."""

from __future__ import annotations

import asyncio
import gc
import os
import select
import signal
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

from textual import constants, events
from textual._compositor import ChopsUpdate
from textual.app import App, SystemCommand
from textual.message import Message
from textual.screen import Screen

from ..core.errors import BadRowsError, TuilabelError
from ..core.frames import VIDEO_SUFFIXES, images_alone, open_frames, videos_under
from ..core.labels import read_labels
from ..core.lk import TrackConfig
from ..core.locking import held_by, try_lock, unlock
from ..core.schema import find_row, read_schema, schema_path
from ..core.store import JOURNAL_SUFFIX, journal_path
from ..core.turn import lines_as_stored, stored_coordinates
from . import countcache
from .graphics import Graphics
from .halfblock import StyleCache
from .keymap import KEYS, Config, key_display
from .probe import Choice
from .replies import ReplyFilter
from .screens import LabelScreen, Other, VideoEntry, VideoListScreen, others_said
from .session import (
    CONSENSUS_NAME,
    Session,
    Settings,
    default_label_path,
    files_by_annotator,
    label_stem,
    open_session,
)

#: How long a key that may begin a terminal reply is held for the rest of it (a reply's
#: characters come in one burst; a person's next key comes far later).
REPLY_WAIT = 0.05
PING = "\x1b[6n"  # DSR: every terminal answers with the cursor position (CSI row;col R)
#: Playback frames on their way to the terminal before the next is skipped: enough to keep
#: a 40 ms link busy, few enough that a key is answered behind at most this many frames.
MAX_IN_FLIGHT = 3


#: How often (seconds) the labeler looks whether its terminal is still there.
TERMINAL_CHECK = 0.5


def terminal_gone(stream) -> bool:
    """Has the terminal behind ``stream`` gone (hung up, or its fd closed or in error)?"""
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):
        return False
    poller = select.poll()
    poller.register(fd, select.POLLIN)
    try:
        events = poller.poll(0)
    except OSError:
        return True
    return any(ev & (select.POLLHUP | select.POLLERR | select.POLLNVAL) for _, ev in events)


T = TypeVar("T")


class ReleaseHeld(Message):
    """The wait for the rest of a terminal reply is over (``offered``: keys offered then)."""

    def __init__(self, offered: int) -> None:
        super().__init__()
        self.offered = offered


class LabelerApp(App):
    """``tuilabel label``: a video, an image folder, or a folder of videos (project mode)."""

    TITLE = "tuilabel"
    ENABLE_COMMAND_PALETTE = True
    #: Project mode: the video list's title, its progress column, and what ctrl+n says
    #: when no video is left.
    LIST_TITLE = (
        " Videos (enter opens; here or in a video, ctrl+n goes to the next you have not "
        "finished, ctrl+u to the next no one else labels; ctrl+l back here)"
    )
    PROGRESS = "labeled"
    #: The list shows the other annotators' label files of each video (a team splits a
    #: project's videos, and labels some twice for their agreement).
    SHOWS_OTHERS = True
    ALL_DONE = "every video is labeled to the end"
    NONE_FREE = (
        "every video you have not labeled to the end, others label or have open (the list's "
        "others column says who; ctrl+n goes to the next of them)"
    )

    def __init__(
        self,
        path: Path,
        annotator: str,
        labels: Path | None = None,
        settings: Settings | None = None,
        keymap: dict[str, str] | None = None,
        config: TrackConfig | None = None,
        set_aside: bool = False,
        render: Choice | None = None,
        out: Path | None = None,
    ) -> None:
        super().__init__()
        self.render_choice = Choice("halfblock", "")
        #: Pictures beside the text in sixel and kitty terminals (None: half blocks).
        self.graphics: Graphics | None = None
        self._last_update: object = None
        # Is the terminal keeping up? During playback each frame is followed by a cursor
        # position query (DSR 6, whose answer Textual's parser turns into a CursorPosition
        # event); a frame is drawn only while fewer than MAX_IN_FLIGHT answers are
        # outstanding: dropped, never queued.
        self._acks = False  # the terminal answered the start-up ping: pings work
        self._pings_out = 0
        self._ping_at = 0.0
        self._ping_wanted = False
        self._terminal_gone = False
        self._replies = ReplyFilter()  # terminal replies that came as keys (late, twice)
        if render is not None:
            self.use_renderer(render)
        self.path = Path(path)
        self.annotator = annotator
        self.labels_path = labels
        #: ``--out``: the label files and schema.csv go here, not beside the videos (videos
        #: on a share one can read but not write, or a dataset's folder left as it is).
        self.out_dir = Path(out) if out is not None else None
        if self.out_dir is not None:
            if self.out_dir.exists() and not self.out_dir.is_dir():
                raise TuilabelError(f"--out {self.out_dir}: is a file, not a folder")
            try:
                self.out_dir.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                msg = f"--out {self.out_dir}: cannot make it ({e.strerror})"
                raise TuilabelError(msg) from None
        self.settings = settings or Settings()
        self.keymap = keymap or {}
        self.track_config = config or TrackConfig.robust()
        self.style_cache = StyleCache()
        self.session: Session | None = None
        self.exit_error: str | None = None  # a one-line error to print after leaving
        #: Frame hints by video path, as the background passes find them (the video list
        #: shows their suggested issues; reopening a video reuses its hints).
        self.hint_cache: dict[str, list] = {}
        self.set_aside = set_aside  # open label files with their bad rows set aside
        #: The video list's frame counts and labeled frames by file, with the file's stamp.
        self._counts: dict[tuple[Path, Callable], tuple[tuple[int, int], Any]] = {}
        self.project = self.path.is_dir() and not is_image_folder(self.path)
        self.videos: list[Path] = []
        self.last_video: Path | None = None  # the list's cursor goes to it on return
        #: The project's subfolders of images and no video (not listed: the list says so).
        self.image_folders: list[Path] = []
        #: Folders of the project that cannot be read (their videos are not listed).
        self.unreadable: list[Path] = []
        if self.project:
            unreadable: list[Path] = []  # (said by the list when it shows)
            self.videos = videos_under(self.path, unreadable=unreadable)
            if self.path in unreadable:
                raise TuilabelError(f"{self.path}: cannot read this folder")
            if not self.videos:
                from ..core.frames import IMAGE_SUFFIXES

                other = sorted({p.suffix for p in self.path.iterdir() if p.is_file()})
                raise TuilabelError(
                    f"{self.path}: no videos ({', '.join(VIDEO_SUFFIXES)}) in this folder or "
                    f"its subfolders, and no images ({', '.join(IMAGE_SUFFIXES)}) in it"
                    + (f"; it has {', '.join(other[:6])} files" if other else "")
                    + ("; HEIC photos: convert them to JPEG first (heif-convert)"
                       if any(x.lower() in (".heic", ".heif") for x in other) else "")
                )  # fmt: skip
            if labels is not None:
                raise TuilabelError("--labels names one label file: give a video, not a folder")
        else:
            self._open(self.path)  # bad video or label file: one clear error, before start-up
            self._say_others(self.path)

    async def on_event(self, event: events.Event) -> None:
        """Keys from the terminal pass the reply filter first (:mod:`.replies`): a
        terminal's reply that reached us as keys is dropped, on every screen."""
        if (
            isinstance(event, events.Key)
            and not event.is_forwarded
            and not self.is_headless  # the Pilot's keys: a test's, never a terminal's
            and not getattr(event, "_tuilabel_passed", False)
            and not self._replies.passes(event.character)
        ):
            await self._pass_on(self._replies.offer(event.character, event))
            if self._replies.held:
                # The release goes through the app's queue, behind any keys that came
                # meanwhile and wait there (a busy machine): those finish the reply first.
                wait = self._replies.wait(REPLY_WAIT, constants.ESCAPE_DELAY)
                release = ReleaseHeld(self._replies.offered)
                self.set_timer(wait, lambda: self.post_message(release))
            return
        await super().on_event(event)

    async def _pass_on(self, keys: list[events.Key]) -> None:
        """Keys the reply filter let through, acted on (and not filtered again)."""
        for key in keys:
            key._tuilabel_passed = True
            await super().on_event(key)

    async def on_release_held(self, message: ReleaseHeld) -> None:
        """No more keys came: the ones held were a person's."""
        if message.offered != self._replies.offered:
            return  # keys came after the wait began: they settled it, or a new wait runs
        await self._pass_on(self._replies.flush())

    def on_mount(self) -> None:
        self._direct_halfblocks()
        self._first_ping()
        if self.keymap:
            self.set_keymap(self.keymap)
        try:  # a closed SSH connection: save, release the lock, leave
            asyncio.get_running_loop().add_signal_handler(signal.SIGHUP, self.action_save_and_quit)
        except (NotImplementedError, RuntimeError, ValueError):
            pass
        self.set_interval(60, self._autosave_schema)
        if not self.is_headless:
            self.set_interval(TERMINAL_CHECK, self._check_terminal)
        if self.project:
            self.push_screen(VideoListScreen())
        else:
            self._show_session()
        gc.freeze()  # start-up objects (textures, caches) need no more GC scans

    # ------------------------------------------------------------------ graphics

    def use_renderer(self, choice: Choice) -> None:
        """Draw frames as ``choice`` says (before the app runs)."""
        self.render_choice = choice
        self.graphics = None
        if choice.renderer != "halfblock":
            if choice.cell_wh is None:
                raise ValueError(f"{choice.renderer} needs the cell size in pixels")
            self.graphics = Graphics(choice.renderer, choice.cell_wh, choice.max_wh)

    def _direct_halfblocks(self) -> None:
        """Half blocks in a real terminal: the frame view's cells written by the graphics
        layer (escape codes made in bulk), not by Textual's compositor, several times faster.
        Headless runs (tests, snapshots) and unusual colour systems keep Textual's strips."""
        if self.graphics is not None or self.is_headless:
            return
        if os.environ.get("TUILABEL_STRIPS"):  # the compositor path, for comparison
            return
        system = self.console.color_system
        if system in ("truecolor", "256") and not os.environ.get("NO_COLOR"):
            self.graphics = Graphics("halfblock", (1, 2), colours=system)

    def _display(self, screen, renderable) -> None:
        self._last_update = renderable
        super()._display(screen, renderable)

    def _end_update(self) -> None:
        # Inside the synchronized update that wrote the text: the pictures it erased, and
        # those queued since, go in the same write. Not kitty's: kitty holds a synchronized
        # update's bytes in a buffer of its own and gives up on it when a frame's picture
        # (megabytes) is in it ("too much data in pending mode", in its log). Its pictures
        # go right after the update, over cells the text left blank.
        after = b""
        if self.graphics is not None and self._driver is not None:
            update, self._last_update = self._last_update, None
            self._pictures_after(update)
            if self.graphics.pending:
                if self.graphics.renderer == "kitty":
                    after = self.graphics.take()
                else:
                    self._driver.write(self.graphics.take().decode())
        super()._end_update()
        if after:
            self._driver.write(after.decode())
        self._send_ping()

    def on_cursor_position(self, _event) -> None:
        if self._pings_out > 0:
            self._pings_out -= 1
        self._acks = True

    def ask_ack(self) -> None:
        """Follow the next screen update with a ping (see :meth:`terminal_behind`)."""
        if self._acks:
            self._ping_wanted = True

    def _first_ping(self) -> None:
        """One ping at start-up: pings are used only with a terminal that answers it."""
        if self._driver is not None and not self.is_headless:
            self._ping()
            self._driver.flush()

    def _ping(self) -> None:
        assert self._driver is not None
        self._driver.write(PING)
        self._pings_out += 1
        self._ping_at = time.monotonic()

    def terminal_behind(self) -> bool:
        """:data:`MAX_IN_FLIGHT` frames on their way to a terminal that has not shown them
        yet (a slow link): the caller skips drawing. A terminal that stopped answering for
        2 s is taken to be up to date again."""
        if self._pings_out < MAX_IN_FLIGHT:
            return False
        if time.monotonic() - self._ping_at > 2.0:
            self._pings_out = 0
            return False
        return True

    def _send_ping(self) -> None:
        if self._ping_wanted and self._driver is not None:
            self._ping_wanted = False
            self._ping()

    def _pictures_after(self, update: object) -> None:
        g = self.graphics
        assert g is not None
        if not isinstance(self.screen, LabelScreen):
            g.hide()
            return
        g.unhide()
        if update is None or g.renderer == "kitty":
            return
        spans = update.spans if isinstance(update, ChopsUpdate) else None
        for widget in (self.screen.view, self.screen.query_one("#loupe")):
            if widget.text_written(spans):
                widget.show_picture()  # fixed palette: quick; the finer one when still

    def flush_graphics(self) -> None:
        """Pictures queued that no text update has carried: written in a sync of their own."""
        g = self.graphics
        if g is None or not g.pending or self._driver is None or not self._running:
            return
        if not isinstance(self.screen, LabelScreen):
            g.hide()
        if g.renderer == "kitty":  # never inside a synchronized update (see _end_update)
            self._driver.write(g.take().decode())
            self._driver.flush()
            return
        self._begin_update()
        self._driver.write(g.take().decode())
        self._last_update = None
        super()._end_update()
        self._driver.flush()

    # ------------------------------------------------------------------ sessions

    def label_path_for(self, video: Path) -> Path:
        """The label file of ``video``: ``--labels``, else its default name beside it or in
        ``--out`` (in the subfolder of ``--out`` that the video's is of the project's)."""
        if self.labels_path is not None:
            return self.labels_path
        path = default_label_path(video, self.annotator)
        return self.schema_folder(video) / path.name if self.out_dir is not None else path

    def schema_folder(self, video: Path) -> Path:
        """Where schema.csv is: the video's folder, or its like below ``--out``. So each
        folder of a project keeps its own label files and schema, as when it is opened by
        itself (two cards' ``GX010001.MP4`` do not meet), and ``--out`` mirrors the tree."""
        folder = Path(video).parent
        if self.out_dir is None:
            return folder
        return self.out_dir / folder.relative_to(self.path) if self.project else self.out_dir

    def schema_name(self) -> str:
        """Whose rows of schema.csv the sessions keep (and the project's list reads)."""
        return self.annotator

    def video_name(self, video: Path) -> str:
        """How the project's list names ``video``: its path below the project's folder."""
        return video.relative_to(self.path).as_posix() if self.project else video.name

    def refuse_twins(self, video: Path, label_path: Path) -> None:
        """One line where another video beside ``video`` would share its label file."""
        if twin := same_stem(video):
            fix = "rename one of them" if self.project else "rename one, or name it with --labels"
            raise TuilabelError(
                f"{video}: {twin.name} beside it is another video of the same name, and the "
                f"two would share the label file {label_path.name}; {fix}"
            )

    def _open(self, video: Path) -> None:
        label_path, folder = self.label_path_for(video), self.schema_folder(video)
        if self.labels_path is None:
            self.refuse_twins(video, label_path)
        if self.out_dir is not None:
            folder.mkdir(parents=True, exist_ok=True)
        hint = OUT_HINT if self.out_dir is None and self.labels_path is None else ""
        check_writable(label_path.parent, f"the label file {label_path.name}", hint)
        check_writable(folder, "schema.csv", OUT_HINT if self.out_dir is None else "")
        source = open_frames(video, random_access=True)
        turns = getattr(source, "turns", 0)  # (a phone's video, stored sideways)
        try:
            self.session = open_session(
                video,
                source,
                self.annotator,
                label_path,
                folder,
                replace(self.settings),
                self.track_config,
                set_aside=self.set_aside,
            )
        except BadRowsError as e:
            source.close()
            if turns:
                shown = source.info.size_wh
                if why := stored_coordinates(label_path, video, turns, source.stored_wh, shown):
                    # Not its rows to set aside: the whole file is in other coordinates.
                    raise TuilabelError(f"{e} — {why}") from None
            raise
        except BaseException:
            source.close()
            raise
        self.session.title = self.video_name(video)
        if turns:
            labels = self.session.labels
            if why := lines_as_stored(labels, label_path, video, turns, source.stored_wh):
                self.session.store.notices.append(why)

    def open_video(self, video: Path) -> None:
        """Project mode: open one of the folder's videos (errors are shown, not fatal)."""
        self.last_video = video
        try:
            self.close_session()
            self._open(video)
        except TuilabelError as e:
            self.notify(str(e), severity="error", timeout=10)
            return
        self._say_others(video)
        self._show_session()

    def _say_others(self, video: Path) -> None:
        """The status bar says who else labels the video just opened, and how far: the
        list says it in its others column, but ctrl+n opens the next video unfinished by
        this annotator, which a teammate may have labeled to the end meanwhile. From the
        figures the list worked out, or kept from an earlier start (a file not read yet:
        its annotator alone; a video opened by itself reads no other's file at start-up)."""
        if not self.SHOWS_OTHERS or self.session is None:
            return
        beside = (
            [v for v in self.videos if v.parent == video.parent]
            if self.project
            else [
                video.parent / n
                for n in _file_names(video.parent)
                if Path(n).suffix.lower() in VIDEO_SUFFIXES
            ]
        )  # (a video opened by itself: the videos beside it, for their longer stems)
        stems = {video.parent: [label_stem(v) for v in beside]}
        frames = self.session.info.frame_count
        try:
            others = self._others(video, {}, stems, frames, wait=False)
        except (TuilabelError, OSError):
            return
        if others:
            # First: at 80 columns the row is cut at its end, and whether a teammate has
            # labeled it already matters more than where one's own labeling stopped.
            said = self.session.last_message
            self.session.last_message = others_said(others) + ("; " + said if said else "")

    def _show_session(self) -> None:
        assert self.session is not None
        store = self.session.store
        if store.recovered:
            self.notify(
                f"recovered {store.recovered} edit(s) from the journal of a session that "
                "did not close",
                timeout=8,
            )
        for note in store.notices:
            self.notify(note, severity="warning", timeout=15)
        self.push_screen(self.label_screen())

    def label_screen(self) -> LabelScreen:
        """The screen the open session is edited on."""
        assert self.session is not None
        return LabelScreen(self.session, self.style_cache, self.project)

    def close_session(self) -> None:
        """Save and close the open video. A save that fails (the label file changed on disk,
        a full disk) raises after the lock is released with the journal kept: nothing lost."""
        if self.session is None:
            return
        self.session.timer.tick()  # the look after the last key, up to q / the next video
        try:
            self.session.save()
        finally:
            self.session.store.close()
            self.session.source.close()
            self.session = None

    def show_list(self) -> None:
        try:
            self.close_session()
        except TuilabelError as e:
            self.notify(str(e), severity="error", timeout=20)
        while len(self.screen_stack) > 2:
            self.pop_screen()
        if not isinstance(self.screen, VideoListScreen):
            self.pop_screen()

    def next_video(self, free: bool = False) -> None:
        """The next video (after the one open, round to the start) this annotator has not
        labeled to the end; ``free``: that no other annotator labels or has open either
        (a team splitting a project: ctrl+n took every one of them to the same video)."""
        current = self.session.source.path if self.session else None
        entries = self.video_entries()
        order = [e.path for e in entries]
        start = order.index(current) + 1 if current in order else 0
        for e in entries[start:] + entries[:start]:
            if e.finished or e.path == current or e.error or (free and e.taken):
                continue
            if not free:
                self.show_list()
                self.open_video(e.path)
                return
            if self._open_if_free(e.path):
                return
        if free and not all(e.finished for e in entries):
            self.notify(self.NONE_FREE)
        else:
            self.notify(self.ALL_DONE)

    def _open_if_free(self, video: Path) -> bool:
        """Open ``video`` if still no other annotator labels it or has it open, looked at
        again under a claim: the video file's lock, held from that look until its journal
        is made, which another labeler's look sees. Without it, two people pressing ctrl+u
        in the same second both found the video free in their lists and both opened it.
        False: someone else is claiming it now, or has it by now. (Labelers on two machines
        over sshfs, whose locks are each machine's own, have the second look alone.)"""
        try:
            claim = try_lock(video)
        except OSError:
            # A video that does not open (opening it says so), or one over NFS, where an
            # exclusive lock needs the file open to write: the second look alone.
            claim = -1
        if claim is None:
            return False
        try:
            again = self.entries_of([video])[0]
            if again.taken:
                return False
            self.show_list()
            self.open_video(video)
        finally:
            if claim >= 0:
                unlock(claim)
        return True

    def video_entries(self, wait: bool = True) -> list[VideoEntry]:
        """The project's videos as the list shows them, found afresh (a card copied in
        meanwhile shows on reload). ``wait=False``: a video whose frames are not counted
        yet (no schema row, not opened since it changed) is not opened but marked
        ``pending``, for the list to show at once and count in the background."""
        unreadable: list[Path] = []
        images: list[Path] = []
        try:
            self.videos = videos_under(self.path, unreadable=unreadable, image_folders=images)
            self.image_folders = images
        except TuilabelError as e:  # the tree grew past the bound: the list as it was
            self.notify(str(e), severity="error", timeout=10)
        if unreadable and unreadable != self.unreadable:  # said once, and when it changes
            self.notify(
                f"{unreadable[0]}: cannot read this folder; its videos are not listed"
                + (f" (nor those of {len(unreadable) - 1} more)" if len(unreadable) > 1 else ""),
                severity="warning",
                timeout=15,
            )
        self.unreadable = unreadable
        return self.entries_of(self.videos, wait)

    def entries_of(self, videos: list[Path], wait: bool = True) -> list[VideoEntry]:
        """The list's rows of ``videos`` (``wait=False``: see :meth:`video_entries`)."""
        schemas: dict[Path, list] = {}  # each folder's schema rows, read once
        names: dict[Path, list[str]] = {}  # each folder's files, listed once
        stems: dict[Path, list[str]] = {}  # the label stems of the folders' videos
        if self.SHOWS_OTHERS:
            folders = {v.parent for v in videos}  # (a worker's call: one video's folder)
            for v in self.videos:
                if v.parent in folders:
                    stems.setdefault(v.parent, []).append(label_stem(v))
        out = []
        for v in videos:
            folder = self.schema_folder(v)
            if folder not in schemas:
                schemas[folder] = read_schema(schema_path(folder))
            row = find_row(schemas[folder], self.schema_name(), v.name)
            frames = row.frames if row else 0
            error, pending, others = "", False, ()
            try:
                if twin := same_stem(v):
                    raise TuilabelError(f"shares its label file with {twin.name}")
                if not frames:
                    frames = self._unchanged(v, _frame_count, work=wait) or 0
                lab_path = self.label_path_for(v)
                n = self._unchanged(lab_path, _labeled_count, work=wait) if lab_path.exists() else 0
                if self.SHOWS_OTHERS:
                    others = self._others(v, names, stems, frames, wait)
                pending = not frames or n is None or any(o.share is None for o in others)
            except TuilabelError as e:
                error, n, pending = str(e), 0, False
            out.append(
                VideoEntry(
                    v,
                    self.video_name(v),
                    frames,
                    None if n is None or not frames else n / frames,
                    row.active_seconds if row else 0.0,
                    row.issues if row else (),
                    error,
                    pending,
                    others,
                )
            )
        return out

    def _others(
        self,
        video: Path,
        names: dict[Path, list[str]],
        stems: dict[Path, list[str]],
        frames: int,
        wait: bool,
    ) -> tuple[Other, ...]:
        """The other annotators' label files of ``video`` (beside it, and in ``--out``'s
        folder for it: a team shares either), each with the share of frames it labels
        (None: not read yet; NaN: it does not read) and whether a labeler has it open now
        (its journal's lock held: one who opened the video and has not saved yet has no
        label file, only the journal). ``names``: each folder's file names, listed once a
        showing; ``stems``: the label stems of each folder's videos."""
        longer = stems.get(video.parent, [])
        stem = label_stem(video)
        files: dict[str, Path] = {}
        listed: dict[Path, set[str]] = {}  # each folder's names, to look up
        for folder in dict.fromkeys((self.schema_folder(video), video.parent)):
            if folder not in names:
                names[folder] = _file_names(folder)
            listed[folder] = set(names[folder])
            cut = len(JOURNAL_SUFFIX)
            journaled = [n[:-cut] for n in names[folder] if n.endswith(JOURNAL_SUFFIX)]
            for who, name in files_by_annotator(names[folder] + journaled, stem, longer).items():
                files.setdefault(who, folder / name)
        files.pop(self.annotator, None)
        files.pop(CONSENSUS_NAME, None)  # (no annotator's: the list of adjudicate shows it)
        out = []
        for who, f in sorted(files.items()):
            there = listed[f.parent]
            try:
                n = self._unchanged(f, _labeled_count, work=wait) if f.name in there else 0
            except (TuilabelError, OSError):
                n = float("nan")  # another's broken file is theirs to mend: "?" here
                try:  # (and until it changes: not read again on each showing)
                    self._counts[f, _labeled_count] = (_stamp(f), n)
                except OSError:
                    pass
            journal = journal_path(f)  # (looked at only where the folder has one)
            held = held_by(journal) if journal.name in there else None
            share = None if n is None or not frames else n / frames
            out.append(Other(who, share, held is not None and held[0] is not None, bool(held)))
        return tuple(out)

    def _unchanged(self, path: Path, count: Callable[[Path], T], work: bool = True) -> T | None:
        """``count(path)``, worked out again only when the file changed (its size or time):
        the list is shown on every return from a video, and a tree of a hundred videos took
        1.6 s to open them all each time, a long video's label file 0.2 s to read.
        ``work=False``: None rather than working it out."""
        stamp = _stamp(path)
        known = self._counts.get((path, count))
        if known is not None and known[0] == stamp:
            return known[1]
        kind = count.__name__.lstrip("_")  # (kept between sessions: frame_count, ...)
        n = countcache.kept(path, kind, stamp)
        if n is None:
            if not work:
                return None
            n = count(path)
            countcache.keep(path, kind, stamp, n)
        self._counts[path, count] = (stamp, n)
        return n

    def _check_terminal(self) -> None:
        """The terminal went away without a hang-up signal (a labeler started on a pty
        by a program that died: no controlling terminal, so no SIGHUP; its reads then end
        or fail, and Textual's input loop would poll the dead terminal at full speed): save
        and leave, as on hang-up."""
        if self._terminal_gone or not terminal_gone(sys.__stdin__):
            return
        self._terminal_gone = True
        self.action_save_and_quit()

    def _autosave_schema(self) -> None:
        if self.session is None:
            return
        try:
            self.session.save_schema()
        except TuilabelError as e:
            self.notify(str(e), severity="error", timeout=10)
        store = self.session.store
        if store.changed_on_disk():
            self.notify(
                f"{store.path.name} changed on disk (not by this labeler). Your edits are safe "
                f"in {store.journal.name}; quitting will not overwrite the file, and the next "
                "start applies them over it.",
                severity="warning",
                timeout=20,
            )

    async def action_quit(self) -> None:
        """Textual's quit (ctrl+q, the command palette's Quit) saves and leaves as 'q' does:
        it left the edits in the journal only, with no label file written and no schema
        row (the time and keys of the session lost)."""
        self.action_save_and_quit()

    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        """The command palette (ctrl+p): the screen's own actions, found by what they do,
        each with its keys as the config maps them (the cursor's moves when searched
        for); then Textual's own, its Quit saving as 'q' does."""
        group = {k.id: k.group for k in KEYS}
        found: dict[str, tuple[str, list[str], object]] = {}
        for key, active in screen.active_bindings.items():
            b = active.binding
            if b.id in group and active.enabled:
                _, keys, _ = found.setdefault(
                    b.id,
                    (b.tooltip or b.description, [], partial(active.node.run_action, b.action)),
                )
                keys.append(key)
        for id_, (title, keys, run) in found.items():
            yield SystemCommand(
                title, "keys: " + key_display(",".join(keys)), run, group[id_] != "move"
            )
        for command in super().get_system_commands(screen):
            if command.title == "Quit":
                command = command._replace(help="save and quit, as q does")
            yield command

    def action_save_and_quit(self) -> None:
        """Save and leave; a save that fails leaves with its one-line error and status 2
        (the journal keeps every edit)."""
        try:
            self.close_session()
        except TuilabelError as e:
            self.exit_error = str(e)
            self.exit(return_code=2)
            return
        self.exit()


def _stamp(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_mtime_ns, st.st_size


def _frame_count(video: Path) -> int:
    with open_frames(video, cache_bytes=0) as src:
        return src.info.frame_count


def _file_names(folder: Path) -> list[str]:
    try:
        return [e.name for e in os.scandir(folder) if not e.name.startswith(".")]
    except OSError:  # (no --out folder yet; one that cannot be read is said elsewhere)
        return []


def _labeled_count(label_file: Path) -> int:
    return len(read_labels(label_file))


def same_stem(video: Path) -> Path | None:
    """Another video beside ``video`` whose label file would have the same name: one whose
    name differs only in its suffix (``walk.mov`` beside ``walk.mp4``), or an image folder
    ``walk/`` beside ``walk.mp4``. The two would share one label file, each video's labels
    read as the other's."""

    def labelable(p: Path) -> bool:
        if p.is_dir():
            return is_image_folder(p)
        return p.suffix.lower() in VIDEO_SUFFIXES and p.is_file()

    if not video.exists():
        return None
    own = label_stem(video)
    return next(
        (
            p
            for p in sorted(video.parent.iterdir())
            if own in (p.stem, p.name)  # by name first: no stat for the folder's others
            and p != video
            and not p.name.startswith(".")
            and label_stem(p) == own
            and labelable(p)
        ),
        None,
    )


def is_image_folder(path: Path) -> bool:
    """A folder of frames: images in it, and no video. A camera's folder keeps the photos
    taken on a walk beside its videos (a GoPro's ``100GOPRO``): that is a folder of videos,
    which had opened as a sequence of its photos, its videos out of reach."""
    return images_alone(_file_names(path))


def settings_from(config: Config | None) -> Settings:
    """The labeler's settings as the config's ``[settings]`` table sets them."""
    settings = Settings()
    for k, v in (config.settings if config is not None else {}).items():
        setattr(settings, k, v)
    return settings


#: What to do about a folder the labeler cannot write (none once ``--out`` is given).
OUT_HINT = "; --out DIR puts the label files and schema.csv in a folder you can write"


def check_writable(folder: Path, what: str, hint: str = "") -> None:
    """One line before a session opens, not a refused save at 'q' after an hour's work (a
    folder that does not exist the label store names, with the file)."""
    folder = folder if str(folder) else Path(".")
    if folder.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        raise TuilabelError(f"{folder}: not writable, and {what} is written there{hint}")


def make_app(
    path: str | os.PathLike[str],
    annotator: str,
    labels: str | None = None,
    config: Config | None = None,
    track: TrackConfig | None = None,
    set_aside: bool = False,
    render: Choice | None = None,
    out: str | os.PathLike[str] | None = None,
) -> LabelerApp:
    """The app factory: the CLI and the tests build the labeler the same way."""
    settings = settings_from(config)
    keymap = config.keymap if config is not None else {}
    return LabelerApp(
        Path(path),
        annotator,
        Path(labels) if labels else None,
        settings,
        keymap,
        track,
        set_aside,
        render,
        Path(out) if out is not None else None,
    )
