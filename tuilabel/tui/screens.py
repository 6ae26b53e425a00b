"""The labeler's screens: labeling (with its go-to-frame prompt), help, issues, the video list."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from rich.text import Text
from textual import events, on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.markup import escape
from textual.screen import ModalScreen, Screen
from textual.widgets import DataTable, Footer, Input, Label, ProgressBar, SelectionList, Static
from textual.widgets.data_table import RowDoesNotExist
from textual.worker import get_current_worker

from ..core.errors import TuilabelError
from ..core.schema import ISSUES
from ..core.track import backward_blend, propagate
from .halfblock import StyleCache
from .hintcache import video_hints_kept
from .keymap import GROUPS, KEYS, MOUSE, bindings, key_display
from .session import Session, issue_names, speed_words
from .widgets import FrameView, Loupe, StatusBar


def _fmt_time(seconds: float) -> str:
    m, s = divmod(int(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


JUMP_CELLS = 5  # ctrl+arrows move the cursor this many cells


def _fmt_stamp(seconds: float) -> str:
    """A video time stamp, m:ss.cc."""
    m, s = divmod(seconds, 60)
    return f"{int(m)}:{s:05.2f}"


class LabelScreen(Screen):
    """Label one video."""

    BINDINGS = bindings()
    DEFAULT_CSS = """
    LabelScreen #side { width: 34; padding: 0 1; }
    LabelScreen #info { height: 1fr; }
    LabelScreen ProgressBar { height: 1; display: none; }
    LabelScreen ProgressBar.busy { display: block; }
    """

    def __init__(self, session: Session, style_cache: StyleCache, project: bool = False) -> None:
        super().__init__()
        self.session = session
        self.style_cache = style_cache
        self.project = project
        self.busy: str | None = None  # what a worker is doing
        self._cancel = False
        self._play_timer = None
        self._play_t0 = 0.0
        self._play_f0 = 0
        self._play_from = 0  # where the playback began (a stop's rewind goes no further)
        self._play_end: int | None = None  # a review plays up to here
        #: Tracking may go on after the review (keep_tracking): set by 't', ended by any
        #: other key but the speed keys ('r' and 'p' too: only the review that follows a
        #: 't' by itself goes on).
        self._going_on = False
        self._goto: str | None = None  # digits typed after 'g', while going to a frame
        self._review_next = False  # 't' finished: review what it tracked (settings)
        self._dragging = False  # the mouse button went down on the frame, on or for a point

    def compose(self) -> ComposeResult:
        g = self.app.graphics
        self.view = FrameView(self.session, self.style_cache, g, id="frame")
        with Horizontal():
            yield self.view
            with Vertical(id="side"):
                yield Loupe(self.session, self.view, self.style_cache, g, id="loupe")
                yield Static(id="info")
        yield ProgressBar(total=100, show_eta=False, id="progress")
        yield StatusBar(id="status")
        yield Footer()

    def on_mount(self) -> None:
        # The active time starts when the frame is first shown: the look before the first
        # key (where does the path go?) is labeling time too.
        self.session.timer.tick()
        # How the frames are drawn, and why, on the second row until the first key: the
        # first row's last field, it is the first to go in a narrow terminal (at 160
        # columns "half blocks (the terminal did not answer)" did not fit).
        if not self.session.last_message:
            self.session.last_message = f"pictures: {self.app.render_choice.label}"
        self.refresh_all()
        self.prefetch()
        self.find_hints()

    @work(thread=True, exclusive=True, group="hints")
    def find_hints(self) -> None:
        """The frame hints, in the background on a decoder of its own at the lowest
        priority (the labeler's frames are not touched); cached by the app for the video
        list."""
        s = self.session
        worker = get_current_worker()
        cached = self.app.hint_cache.get(str(s.source.path))
        if cached is None:
            try:
                cached = video_hints_kept(s.source.path, cancel=lambda: worker.is_cancelled)
            except TuilabelError:
                return
            if worker.is_cancelled:
                return
        self.app.call_from_thread(self._hints_done, cached)

    def _hints_done(self, hints) -> None:
        self.app.hint_cache[str(self.session.source.path)] = hints
        self.session.set_hints(hints)
        self.update_status()

    # ------------------------------------------------------------------ display

    def refresh_all(self, cursor_only: bool = False, playing: bool = False) -> None:
        """Redraw after a change; while playing the loupe waits (fewer bytes a frame)."""
        if cursor_only:
            self.view.move_cursor()
        else:
            self.view.invalidate()
        if not playing:
            loupe = self.query_one(Loupe)
            if loupe.graphics is not None:
                loupe.show_picture()
            else:
                loupe.refresh()
        self.update_status()

    def update_status(self) -> None:
        s = self.session
        n = s.info.frame_count
        t = s.frame / s.info.fps
        state = self.busy or ("playing" if self._play_timer else "ready")
        if s.grabbed is not None:
            state = f"point {s.grabbed} grabbed"
        lab = s.current()
        src = lab.source if lab else "unlabeled"
        # (rank, words): at a narrow width the highest ranks go first (fit_fields), so the
        # frame, the state and the active path stay; at 80 columns the fields were cut off
        # in their order after "play 1x", the annotator's time and the renderer with them.
        fields = [
            (0, f"frame {s.frame}/{n - 1} {_fmt_stamp(t)} [{src}]"),
            *s.mode_fields(),
            (4, f"labeled {s.labeled_fraction():.0%}"),
            (3, f"keyframes {len(s.labels.keyframes())}"),
            (0, state),
            (5, f"play {speed_words(s.settings.playback_speed)}"),
            (2, _path_words(s)),
            (6, f"width {_width(s):.0f}"),
            (7, f"blend {'on' if s.settings.blend else 'off'}"),
            (5, f"{s.annotator} {_fmt_time(s.timer.total)}"),
            (8, self.app.render_choice.label),
        ]
        # The second row: what the frames suggest here and the last message, whole (on the
        # first row a message was cut off past its fields: "tracking stopped: ... first and").
        flags = s.hints.get(s.frame)
        notes = [issue_names(flags)] if flags else []
        if s.last_message:
            notes.append(s.last_message)
        self.query_one(StatusBar).show(fields, " | ".join(notes))
        path = s.current_path()
        info = self.query_one("#info", Static)
        # A long name (a card's DCIM/100GOPRO/...) cut in its middle: its ends tell apart.
        title = middle_cut(s.title or s.video_name, info.content_size.width or 32)
        lines = [f"[b]{escape(title)}[/b]"]
        for (r, g, b), words in s.legend():
            lines.append(f"[rgb({r},{g},{b})]━━[/] {escape(words)}")
        lines += [f"cursor {s.cursor[0]:.1f}, {s.cursor[1]:.1f}", ""]
        numbers = s.path_numbers()
        if len(numbers) > 1 or s.path_idx:
            lines.insert(
                len(lines) - 1,
                "paths "
                + " ".join(f"[b]{i}[/b]" if i == s.path_idx else str(i) for i in numbers)
                + ("" if s.path_idx in numbers else f" (active {s.path_idx}: empty here)"),
            )
        if path:
            for i, (x, y) in enumerate(path.points):
                mark = ">" if s.grabbed == i else " "
                lines.append(f"{mark}{i}: {x:7.1f} {y:6.1f}")
        else:
            lines.append("no points: space adds one")
        stop = s.stops.get(s.frame)
        if stop:
            lines += ["", f"[yellow]stopped here:[/] {escape(stop.describe())}"]
        if s.schema_row.issues:
            lines += ["", "issues: " + ", ".join(ISSUES[i] for i in s.schema_row.issues)]
        if s.suggested and not s.suggestions_reviewed:
            lines += ["", "[dim]suggested: " + ", ".join(ISSUES[i] for i in s.suggested) + "[/]"]
        info.update("\n".join(lines))

    def on_frame_view_pointer(self, message: FrameView.Pointer) -> None:
        """The mouse over the frame (where the terminal reports it): a click grabs the point
        under it, or adds one there (both counted as a key); a drag moves the grabbed point;
        the wheel steps a frame."""
        s = self.session
        if message.kind == "wheel":
            self.action_step(message.step)
        elif message.kind == "up":
            self._dragging = False
        elif message.kind == "down":
            self._key()
            self._dragging = False
            if message.xy is not None and self._editable():
                cw, ch = self._cell_source_px()
                self._dragging = bool(s.click(message.xy, reach=max(cw, ch, 4.0)))
                self.refresh_all()
            else:
                self.update_status()
        elif message.kind == "drag" and self._dragging and not self.busy:
            s.timer.tick()
            s.drag(message.xy, reach=self._cell_source_px()[1])
            self.refresh_all()

    def _cell_source_px(self) -> tuple[float, float]:
        """A cell's width and height in source pixels: how finely the mouse points."""
        scale = self.view.fit().scale
        cw, ch = self.view.cell_wh
        return cw / scale, ch / scale

    def on_frame_view_still(self, _message: FrameView.Still) -> None:
        """Sixel: the view has been still a moment; the loupe gets its finer palette too."""
        loupe = self.query_one(Loupe)
        if loupe.graphics is not None:
            loupe.show_picture(adaptive=True)
            self.app.call_after_refresh(self.app.flush_graphics)

    # ------------------------------------------------------------------ helpers

    def _key(self, keep_playing: bool = False, goes_on: bool = False) -> None:
        """Every key of the labeler: the active time, the key count, the message cleared;
        a playback stops (the keys that steer it, ``keep_playing``, excepted) so that no key
        acts on a frame that is moving on; tracking no longer goes on by itself after a
        review (the speed keys, ``goes_on``, excepted)."""
        self.session.timer.tick()
        self.session.keys_pressed += 1
        self.session.last_message = ""
        self._going_on = self._going_on and goes_on
        if not keep_playing:
            self._stop_playing()

    def _editable(self) -> bool:
        if self.busy:
            self.session.last_message = f"busy: {self.busy} (esc cancels)"
            self.update_status()
            return False
        return True

    def _coarse(self) -> float:
        """One cell's width in source pixels (in graphics modes too, where the view has
        several pixels per cell): the arrow keys' step."""
        return max(1.0, round(self._cell_source_px()[0]))

    def _leave_frame(self) -> None:
        k = self.session.take_blend()
        if k is not None:
            self.run_blend(k)

    # ------------------------------------------------------------------ actions

    def _move_by(self, dx: float, dy: float) -> None:
        """Move the cursor (and the grabbed point, if any) by (dx, dy) source pixels."""
        self._key()
        moved_point = self.session.grabbed is not None
        if moved_point and not self._editable():
            return
        self.session.move(dx, dy)
        self.refresh_all(cursor_only=not moved_point)

    def action_move(self, dx: int, dy: int) -> None:
        step = self._coarse()
        self._move_by(dx * step, dy * step)

    def action_shift_line(self, d: int) -> None:
        step = self._coarse()
        self._edit(lambda: self.session.shift_line(d * step))

    def action_speed(self, d: int) -> None:
        """Slower or faster playback; a running playback goes on from here at the new
        speed."""
        self._key(keep_playing=True, goes_on=True)
        self.session.change_speed(d)
        if self._play_timer is not None:
            self._play_t0, self._play_f0 = time.monotonic(), self.session.frame
        self.update_status()

    def action_jump(self, dx: int, dy: int) -> None:
        self.action_move(dx * JUMP_CELLS, dy * JUMP_CELLS)

    def action_fine(self, dx: int, dy: int) -> None:
        self._move_by(dx, dy)

    def _edit(self, edit: Callable[[], object]) -> None:
        """A key that edits labels: run ``edit`` unless a worker is busy, then redraw."""
        self._key()
        if self._editable():
            edit()
            self.refresh_all()

    def action_add_point(self) -> None:
        self._edit(lambda: self.session.add_point(reach=self._cell_source_px()[1]))

    def action_extend_point(self) -> None:
        self._edit(self.session.extend_point)

    def action_insert_point(self) -> None:
        self._edit(self.session.insert_point)

    def action_grab(self, step: int) -> None:
        self._key()
        self.session.grab(step)
        self.refresh_all()

    def action_release(self) -> None:
        self._key()
        if self.busy:
            self._cancel = True
            self.session.last_message = "cancelling ..."
        elif self._play_timer:
            self.action_play()
        self.session.release()
        self.refresh_all()

    def action_delete_point(self) -> None:
        self._edit(self.session.delete_point)

    def action_copy_previous(self) -> None:
        self._edit(self.session.copy_previous)

    def action_new_path(self) -> None:
        self._edit(lambda: self.session.new_path(reach=self._cell_source_px()[1]))

    def action_switch_path(self, step: int) -> None:
        self._edit(lambda: self.session.switch_path(step))

    def action_delete_path(self) -> None:
        self._edit(self.session.delete_path)

    def action_undo(self) -> None:
        self._edit(self.session.undo)

    def action_redo(self) -> None:
        self._edit(self.session.redo)

    def action_width(self, sign: int) -> None:
        self._edit(lambda: self.session.change_width(sign))

    def action_toggle_blend(self) -> None:
        self._key()
        s = self.session
        s.settings.blend = not s.settings.blend
        s.last_message = f"backward blend {'on' if s.settings.blend else 'off'}"
        self.update_status()

    def action_toggle_overlay(self) -> None:
        self._key()
        self.view.show_overlay = not self.view.show_overlay
        self.refresh_all()

    def go(self, f: int) -> None:
        if f != self.session.frame:
            self._leave_frame()
        self.session.goto(f)
        self.refresh_all()
        self.prefetch()

    def action_step(self, d: int) -> None:
        self._key()
        self.go(self.session.frame + d)

    def action_skip(self, d: int) -> None:
        self._key()
        self.go(self.session.frame + d * self.session.settings.skip_frames)

    def action_attention(self, d: int) -> None:
        self._key()
        f = self.session.next_attention(d)
        if f is not None:
            self.go(f)
            self.session.last_message = self.session.attention_reason(f)
            self.update_status()
        else:
            self.update_status()

    def action_goto(self) -> None:
        """Go to a frame typed in the status line (digits, enter; esc cancels): no dialog,
        so the keys typed right after enter are the labeler's, however fast."""
        if self._goto is not None:  # begun already, by on_key (see there)
            return
        self._key()
        self._goto = ""
        self._goto_prompt()

    def _goto_keys(self) -> set[str]:
        """The keys bound to go-to (``g``, or as the config remaps it)."""
        keymap = getattr(self.app, "keymap", {}) or {}
        keys = keymap.get("goto") or next(k.keys for k in KEYS if k.id == "goto")
        return {k.strip() for k in keys.split(",")}

    def _goto_prompt(self) -> None:
        n = self.session.info.frame_count
        self.session.last_message = (
            f"go to frame (0..{n - 1}): {self._goto}_  (enter goes, esc cancels)"
        )
        self.update_status()

    def on_key(self, event: events.Key) -> None:
        if self._goto is None:
            # The go-to key begins its prompt here, in the screen's own order of keys: as a
            # binding its action ran later, in the app, and a digit typed fast after it
            # (at start-up, while the app was busy) could reach this handler first and be
            # lost (1 in 10 runs of "g 5 0 enter" 20 ms apart, right after the first frame).
            if event.key in self._goto_keys():
                event.stop()
                event.prevent_default()
                self.action_goto()
            return
        event.stop()
        event.prevent_default()
        self.session.keys_pressed += 1
        if event.character is not None and event.character.isdigit():
            if len(self._goto) < 10:
                self._goto += event.character
            self._goto_prompt()
        elif event.key == "backspace":
            self._goto = self._goto[:-1]
            self._goto_prompt()
        elif event.key == "enter":
            typed, self._goto = self._goto, None
            self.session.last_message = ""
            if typed:
                self.go(min(int(typed), self.session.info.frame_count - 1))
            else:
                self.update_status()
        elif event.key == "escape":
            self._goto = None
            self.session.last_message = "go to: cancelled"
            self.update_status()

    def action_play(self) -> None:
        self._key(keep_playing=True)
        if self._stop_playing():
            s = self.session
            back = round(s.settings.stop_rewind * s.info.fps * s.settings.playback_speed)
            to = max(self._play_from, s.frame - back)
            if back and to != s.frame:  # back by the reaction time (settings: stop_rewind)
                s.last_message = f"stopped; {s.frame - to} frame(s) back (stop_rewind)"
                self.go(to)
            self.update_status()
            return
        self._play_end = None
        self._start_playing()

    def _stop_playing(self) -> bool:
        """Stop a playback; False if none was running."""
        if self._play_timer is None:
            return False
        self._play_timer.stop()
        self._play_timer = None
        self.refresh_all()  # the loupe, which waited while playing
        return True

    def _start_playing(self) -> None:
        self._play_t0, self._play_f0 = time.monotonic(), self.session.frame
        self._play_from = self.session.frame
        self._play_timer = self.set_interval(1 / self.session.info.fps, self._play_tick)
        self.update_status()

    def action_review(self) -> None:
        """Play the frames the last 't' tracked, from its start to its end (p stops)."""
        self._key()
        self._review()

    def _review(self) -> None:
        run = self.session.last_run
        if run is None:
            self.session.last_message = "nothing tracked yet to review"
            self.update_status()
            return
        self._stop_playing()
        self.go(run[0])
        self._play_end = run[1]
        self._start_playing()

    def _play_tick(self) -> None:
        # Frames are taken by the clock: when drawing is slower than the video, or the
        # terminal has not yet shown the frames sent (a slow SSH link), frames are dropped
        # rather than queued.
        s = self.session
        s.timer.tick()  # a person watching a playback is at work, keys or none
        rate = s.info.fps * s.settings.playback_speed
        f = self._play_f0 + int((time.monotonic() - self._play_t0) * rate)
        end = s.info.frame_count - 1 if self._play_end is None else self._play_end
        goes_on = False
        if f >= end:  # the end: stopped by itself (no key pressed)
            f = end
            goes_on = self._going_on
            self._stop_playing()
        elif self.app.terminal_behind():
            return
        if f != s.frame:
            s.goto(f)
            playing = self._play_timer is not None
            self.refresh_all(playing=playing)
            if playing:
                self.app.ask_ack()
        if goes_on and s.tracking_goes_on():  # nothing drifted: on
            self._track(counted=False)

    def action_issues(self) -> None:
        self._key()

        def done(result: tuple[list[str], str] | None) -> None:
            if result is not None:
                issues, notes = result
                for key in ISSUES:
                    self.session.toggle_issue(key, key in issues)
                self.session.set_notes(notes)
                self.session.save_schema()
                self.session.suggestions_reviewed = True
                self.session.last_message = "issues saved"
            self.update_status()

        ticked, suggested = self.session.issues_to_show()
        self.app.push_screen(IssuesScreen(ticked, self.session.schema_row.notes, suggested), done)

    def action_help(self) -> None:
        self.session.keys_pressed += 1
        self.app.push_screen(HelpScreen())

    def action_quit_app(self) -> None:
        self.session.keys_pressed += 1
        self.app.action_save_and_quit()

    def action_next_video(self, free: bool = False) -> None:
        if self.project:
            self.app.next_video(free)
        else:
            self.session.last_message = "not in project mode (open a folder of videos)"
            self.update_status()

    def action_video_list(self) -> None:
        if self.project:
            self.app.show_list()

    # ------------------------------------------------------------------ workers

    def action_track(self) -> None:
        self._track()

    def _track(self, counted: bool = True) -> None:
        """'t' (``counted``: a key), or tracking going on by itself after a review."""
        if counted:
            self._key()
        if not self._editable():
            return
        req = self.session.track_request()
        if req is None:
            self.update_status()
            return
        blend_k = self.session.take_blend()
        self._going_on = True
        self.run_track(req, blend_k)

    def _start(self, what: str) -> None:
        self.busy = what
        self._cancel = False
        bar = self.query_one(ProgressBar)
        bar.add_class("busy")
        bar.update(total=100, progress=0)
        self.update_status()

    def _progress(self, done: int, total: int) -> None:
        self.app.call_from_thread(
            self.query_one(ProgressBar).update, total=max(total, 1), progress=done
        )

    def _tracked(self, run) -> None:
        """A track is done: its frames applied; reviewed next where the settings say so
        (not after esc cancelled it)."""
        self.session.apply_track(run)
        self.session.timer.tick()  # waited for (a track going on by itself: no key)
        self._review_next = (
            bool(run.frames) and self.session.settings.review_after_track and not self._cancel
        )

    def _finish(self) -> None:
        self.busy = None
        self.query_one(ProgressBar).remove_class("busy")
        self.refresh_all()
        if self._review_next:
            self._review_next = False
            self._review()

    @work(thread=True, exclusive=True, group="track")
    def run_track(self, req, blend_k: int | None) -> None:
        s = self.session
        self.app.call_from_thread(self._start, "tracking")
        try:
            if blend_k is not None:
                res = backward_blend(
                    s.source,
                    s.labels,
                    blend_k,
                    s.config,
                    s.geom,
                    progress=self._progress,
                    cancel=lambda: self._cancel,
                )
                self.app.call_from_thread(s.apply_blend, res)
            run = propagate(
                s.source,
                req.start,
                req.label,
                req.n_frames,
                s.config,
                s.geom,
                stop_at=req.stop_at,
                velocity=req.velocity,
                progress=self._progress,
                cancel=lambda: self._cancel,
            )
            self.app.call_from_thread(self._tracked, run)
        except TuilabelError as e:
            self.app.call_from_thread(self.app.notify, str(e), severity="error")
        finally:
            self.app.call_from_thread(self._finish)

    @work(thread=True, exclusive=True, group="track")
    def run_blend(self, k: int) -> None:
        s = self.session
        self.app.call_from_thread(self._start, f"blending to frame {k}")
        try:
            res = backward_blend(
                s.source,
                s.labels,
                k,
                s.config,
                s.geom,
                progress=self._progress,
                cancel=lambda: self._cancel,
            )
            self.app.call_from_thread(s.apply_blend, res)
        except TuilabelError as e:
            self.app.call_from_thread(self.app.notify, str(e), severity="error")
        finally:
            self.app.call_from_thread(self._finish)

    @work(thread=True, exclusive=True, group="prefetch")
    def prefetch(self) -> None:
        """Decode the next frames ahead, so that stepping on is instant: from the frame shown
        itself (it may not be read yet: decoding past it first would make the view's read of
        it a seek back)."""
        s = self.session
        worker = get_current_worker()
        for f in range(s.frame, min(s.frame + 9, s.info.frame_count)):
            if worker.is_cancelled or self.busy:
                return
            try:
                s.source.read(f)
            except TuilabelError:
                return


class IssuesScreen(ModalScreen[tuple[list[str], str] | None]):
    """The thesis's issue categories for this video, and free-text notes."""

    DEFAULT_CSS = """
    IssuesScreen { align: center middle; }
    IssuesScreen Vertical {
        width: 60; height: auto; max-height: 100%; border: round $accent; padding: 0 1;
    }
    IssuesScreen SelectionList { height: 13; }
    IssuesScreen Label { width: 1fr; }
    """
    BINDINGS = [Binding("escape", "close", "save and close"), Binding("ctrl+s", "close", "save")]

    def __init__(
        self, issues: tuple[str, ...], notes: str, suggested: tuple[str, ...] = ()
    ) -> None:
        super().__init__()
        self.issues = issues
        self.notes = notes
        self.suggested = suggested

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label("Issues met in this video (space toggles, tab to notes, esc saves)")
            if self.suggested:
                yield Label("(suggested: what the frames show; keep or clear them)")
            yield SelectionList[str](
                *[
                    (name + (" (suggested)" if key in self.suggested else ""), key,
                     key in self.issues)
                    for key, name in ISSUES.items()
                ]
            )  # fmt: skip
            yield Input(value=self.notes, placeholder="notes")

    def on_resize(self) -> None:
        # The list gives up rows where the screen is short (at 15 rows the dialog ran past
        # it, the title and the notes off screen): the border, the title's two rows, the
        # suggestion's and the notes' three stay.
        rest = 2 + 2 + (1 if self.suggested else 0) + 3
        self.query_one(SelectionList).styles.height = max(3, min(13, self.size.height - rest))

    def action_close(self) -> None:
        chosen = list(self.query_one(SelectionList).selected)
        self.dismiss((chosen, self.query_one(Input).value))

    @on(Input.Submitted)
    def submitted(self) -> None:
        self.action_close()


class HelpScreen(ModalScreen[None]):
    """Every binding, generated from the keymap (as remapped by the config)."""

    WIDTH = 80  # the box's width, its border included
    DEFAULT_CSS = f"""
    HelpScreen {{ align: center middle; }}
    HelpScreen > Vertical {{ width: {WIDTH}; height: 90%; border: round $accent; }}
    HelpScreen DataTable {{ height: 1fr; }}
    """
    BINDINGS = [Binding("escape,q,question_mark,f1", "close", "close")]

    def compose(self) -> ComposeResult:
        keymap = getattr(self.app, "keymap", {}) or {}
        rows: list[tuple[str, str]] = []
        for group, title in GROUPS.items():
            # The title in the wide column: in the keys column it made that column as wide
            # as the longest title, and cut every description short.
            rows.append(("", f"[b]{title}[/b]"))
            for k in KEYS:
                if k.group == group:
                    rows.append((key_display(keymap.get(k.id, k.keys)), k.description))
        rows.append(("", "[b]Mouse, where the terminal reports it (tmux: set -g mouse on)[/b]"))
        rows += list(MOUSE)
        table = DataTable(zebra_stripes=True, cursor_type="row")
        keys_w = max(len(keys) for keys, _ in rows)
        # The box, narrower in a terminal narrower than it (at 74 columns its right edge
        # and the descriptions' ends were off the screen).
        width = min(self.WIDTH, self.app.size.width or self.WIDTH)
        # What the box leaves the descriptions (its border, the cells' padding, a scroll
        # bar): a longer one wraps in a taller row rather than running past the box's edge.
        table.add_column("keys", width=keys_w)
        table.add_column("action", width=width - 2 - keys_w - 4 - 2)
        for keys, what in rows:
            table.add_row(keys, what, height=None)
        box = Vertical()
        box.styles.width = width
        with box:
            yield Label(" tuilabel: keys (ctrl+p: command palette; esc closes)")
            yield table

    def action_close(self) -> None:
        self.dismiss(None)


class Other(NamedTuple):
    """Another annotator's label file of a video, as the list shows it."""

    who: str
    share: float | None  # of the frames labeled (None: not worked out yet; NaN: unreadable)
    open: bool = False  # a labeler has it open now (its journal's lock is held)
    #: It has a journal: a labeler has it open (so every ``open`` one; on a share whose
    #: locks other machines do not see, sshfs, the lock is not seen held), or left it in
    #: a crash.
    journal: bool = False


@dataclass
class VideoEntry:
    path: Path
    name: str  # its path below the project's folder
    frames: int  # 0: not counted yet, or it does not open
    labeled: float | None  # the share of frames labeled (None: not worked out yet)
    active: float
    issues: tuple[str, ...]
    error: str = ""
    pending: bool = False  # figures still to work out: the list does so meanwhile
    #: The other annotators' label files of the video (see :class:`Other`).
    others: tuple[Other, ...] = ()

    @property
    def finished(self) -> bool:
        return self.frames > 0 and self.labeled is not None and self.labeled >= 1.0

    @property
    def taken(self) -> bool:
        """Another annotator labels it: has labeled frames of it (or a file of it that does
        not read), or has it open now (a journal of theirs: see :attr:`Other.journal`)."""
        return any(o.journal or (o.share is not None and not o.share <= 0) for o in self.others)


def _path_words(s) -> str:
    """``path 1 (2 on frame)`` in the status line when a frame has several paths (or the
    active one is not the first)."""
    numbers = s.path_numbers()
    if len(numbers) <= 1 and s.path_idx == 0:
        return ""
    return f"path {s.path_idx} ({len(numbers)} on frame)"


def _width(s) -> float:
    path = s.current_path()
    return path.width if path is not None and path.width else s.shape.max_width


def middle_cut(name: str, width: int) -> str:
    """``name`` whole when it fits in ``width`` cells, else its start and end around ``…``."""
    if len(name) <= width:
        return name
    keep = max(1, width - 1)
    head = (keep + 1) // 2
    return name[:head] + "…" + name[len(name) - (keep - head) :]


def list_summary(entries: list[VideoEntry], progress: str = "labeled") -> str:
    """The project in a line: videos done, frames done, the active time (``progress``:
    what the share of frames counts, ``labeled`` or ``decided``)."""
    known = [e for e in entries if e.labeled is not None and not e.error and e.frames]
    frames = sum(e.frames for e in known)
    done = round(sum(e.labeled * e.frames for e in known))
    share = f" ({done / frames:.0%})" if frames else ""
    line = (
        f" {sum(1 for e in known if e.finished)} of {len(entries)} videos {progress} to the "
        f"end; {done:,} of {frames:,} frames {progress}{share}; "
        f"{_fmt_time(sum(e.active for e in entries))} active"
    )
    counting = sum(1 for e in entries if e.pending)
    return line + (f"; working out the figures of {counting} video(s)…" if counting else "")


def others_cell(others: tuple[Other, ...]) -> str:
    """``alice 100%, bob 40% open``: who else labels the video, how far ("…" not read yet,
    "?" a file that does not read), and who has it open in a labeler now."""

    def share(x: float | None) -> str:
        return "…" if x is None else "?" if x != x else f"{x:.0%}"

    return ", ".join(f"{o.who} {share(o.share)}{' open' if o.open else ''}" for o in others)


def others_said(others: tuple[Other, ...]) -> str:
    """The status bar's ``also labeled by bob (to the end), carol 40% (open now)``: the
    others column as a sentence, a file not read yet by its annotator's name alone."""

    def share(x: float | None) -> str:
        if x is None:
            return ""
        if x != x:
            return " (a file that does not read)"
        return " (to the end)" if x >= 1 else f" {x:.0%}"

    return "also labeled by " + ", ".join(
        f"{o.who}{share(o.share)}{' (open now)' if o.open else ''}" for o in others
    )


class VideoListScreen(Screen):
    """Project mode: the folder's videos for this annotator."""

    BINDINGS = [
        Binding("q", "app.save_and_quit", "quit"),
        Binding("r", "reload", "reload"),
        Binding("slash", "find", "find"),
        Binding("escape", "unfind", "all", show=False),
        Binding("ctrl+n", "next", "next unfinished", show=False),
        Binding("ctrl+u", "next(True)", "next no one else labels", show=False),
    ]
    # The title wraps (at 80 columns it was cut off at "ctrl+l bac").
    # The table scrolls in the room left (a project of a hundred videos scrolled the whole
    # screen, the title out of sight).
    DEFAULT_CSS = """
    VideoListScreen > Label { width: 1fr; }
    VideoListScreen > DataTable { height: 1fr; }
    VideoListScreen > #summary { color: $text-muted; }
    VideoListScreen > #find { display: none; }
    VideoListScreen > #find.shown { display: block; }
    """

    #: '/': only the videos whose name (path below the project) holds this, any case.
    needle = ""
    #: The videos the running suggestions pass was given.
    _suggesting: set[Path] = set()  # (replaced, never changed in place)

    def on_mount(self) -> None:
        #: Videos whose pass failed: their column says "?" (a reload while the pass goes
        #: on showed them as still to come, "…", for good).
        self._unmeasured: set[Path] = set()
        self.action_reload()

    AUTO_FOCUS = "#videos"  # not the hidden find box, which comes first

    def compose(self) -> ComposeResult:
        yield Label(self.app.LIST_TITLE)
        yield Input(placeholder="part of a name (enter: to the list; esc: every video)", id="find")
        yield DataTable(cursor_type="row", id="videos")
        yield Label(id="summary")
        yield Footer()

    def on_screen_resume(self) -> None:
        self.action_reload()
        # Back from a video: the cursor on it (ctrl+n and ctrl+u move on from where the
        # list was left, and the cursor stayed there).
        if (video := self.app.last_video) is not None:
            table = self.query_one(DataTable)
            try:
                table.move_cursor(row=table.get_row_index(str(video)))
            except RowDoesNotExist:  # (not among the videos a name typed after '/' shows)
                pass

    def on_screen_suspend(self) -> None:
        # A video is open: its labeler gets the CPU; the reload on return goes on.
        self.workers.cancel_group(self, "suggest")
        self.workers.cancel_group(self, "count")

    def action_reload(self, wait: bool = False) -> None:
        """The table anew; videos not counted yet (a project's first showing: a hundred
        videos took 2.6 s to open) show at once and are counted in the background."""
        table = self.query_one(DataTable)
        row = table.cursor_row
        table.clear(columns=True)
        entries = self.app.video_entries(wait=wait)
        every = len(entries)
        if self.needle:
            entries = [e for e in entries if self.needle.casefold() in e.name.casefold()]
        others = {e.path: others_cell(e.others) for e in entries}
        wide = max(map(len, others.values()), default=0)
        # Whole names; cut in the middle only when the longest does not fit beside the
        # other columns (their ends tell walks apart: path-walk-a, path-walk-b).
        room = max(12, self.size.width - 60 - (min(wide, 30) + 2 if wide else 0))
        width = min(room, max([len("video")] + [len(e.name) for e in entries]))
        table.add_column("video", width=width)
        table.add_columns("frames", self.app.PROGRESS)
        if wide:  # (a project only one annotator labels has no column for others)
            table.add_column("others", width=min(wide, 30))
        table.add_columns("active", "issues", "suggested")
        from ..core.hints import suggested_issues

        cache = self.app.hint_cache
        for e in entries:
            hints = cache.get(str(e.path))
            sug = None if hints is None else suggested_issues(hints)
            done = "…" if e.labeled is None else f"{e.labeled:.0%}"
            cells = [  # names and errors as plain text, never markup
                Text(middle_cut(e.name, width)),
                str(e.frames) if e.frames else "…" if e.pending else "?",
                Text(e.error[:40]) if e.error else done,
            ]
            if wide:
                cells.append(Text(middle_cut(others[e.path], 30)))
            cells += [
                _fmt_time(e.active),
                ", ".join(e.issues),
                "?" if e.path in self._unmeasured else "…" if sug is None else ", ".join(sug),
            ]
            table.add_row(*cells, key=str(e.path))
        table.move_cursor(row=min(row, table.row_count - 1))  # where it was (r, a recount)
        summary = list_summary(entries, self.app.PROGRESS)
        if images := self.app.image_folders:
            # Not videos: a time-lapse's frames, a walk's photos (which of them is a
            # sequence to label, the person knows); said, not left out unsaid.
            first = images[0].relative_to(self.app.path).as_posix()
            more = f" and {len(images) - 1} more" if len(images) > 1 else ""
            summary += (
                f"; not listed, folders of images: {first}/{more} (tuilabel label FOLDER "
                "labels one as a video)"
            )
        if self.needle:
            held = f" {len(entries)} of {every} videos hold {self.needle!r} (esc: all);"
            summary = held + summary
        self.query_one("#summary", Label).update(Text(summary))
        pending = [e.path for e in entries if e.pending]
        if pending:
            self.count_frames(pending)
        todo = [e.path for e in entries if str(e.path) not in cache]
        running = any(w.group == "suggest" and not w.is_finished for w in self.workers)
        if not (running and set(todo) <= self._suggesting):
            # (A reload of the videos it is on, a letter typed after '/', lets it go on: a
            # new pass would begin the video it was on again, for a long one minutes.)
            self._suggesting = set(todo)
            self.find_suggestions(todo)

    def action_next(self, free: bool = False) -> None:
        """ctrl+n / ctrl+u from the list: as in a video (the next from the top)."""
        self.app.next_video(free)

    def action_find(self) -> None:
        """'/': a name to find; the list shows the videos that hold it as it is typed."""
        find = self.query_one("#find", Input)
        find.add_class("shown")
        find.focus()

    @on(Input.Changed, "#find")
    def _found(self, event: Input.Changed) -> None:
        self.needle = event.value.strip()
        self.action_reload()

    @on(Input.Submitted, "#find")
    def _to_list(self) -> None:
        self.query_one(DataTable).focus()

    def action_unfind(self) -> None:
        """esc: every video again."""
        find = self.query_one("#find", Input)
        find.remove_class("shown")
        self.query_one(DataTable).focus()
        find.value = ""  # (its Changed, where it held something, shows every video)

    @work(thread=True, exclusive=True, group="count")
    def count_frames(self, videos: list[Path]) -> None:
        """What the list shows of each video that takes time, one after another (its frame
        count, its label files' labeled frames, the other annotators' too); then the table
        anew (a video that does not open shows its error then)."""
        worker = get_current_worker()
        for v in videos:
            if worker.is_cancelled:
                return
            try:
                self.app.entries_of([v])
            except TuilabelError:
                pass  # said by the reload, which reads it again
        if not worker.is_cancelled:
            self.app.call_from_thread(self.action_reload, True)

    @work(thread=True, exclusive=True, group="suggest")
    def find_suggestions(self, videos: list[Path]) -> None:
        """The issues each video's frames suggest, one video after another, in the
        background; each shows in the table when found."""
        worker = get_current_worker()
        for v in videos:
            if worker.is_cancelled:
                return
            try:
                hints = video_hints_kept(v, cancel=lambda: worker.is_cancelled)
            except TuilabelError:
                self.app.call_from_thread(self._suggested, v, None)
                continue
            if worker.is_cancelled:
                return
            self.app.call_from_thread(self._suggested, v, hints)

    def _suggested(self, video: Path, hints) -> None:
        from ..core.hints import suggested_issues

        if hints is not None:
            self.app.hint_cache[str(video)] = hints
            self._unmeasured.discard(video)
        else:  # the video does not open (its error shows already): "?", on reloads too
            self._unmeasured.add(video)
        table = self.query_one(DataTable)
        try:
            col = table.ordered_columns[-1].key
            text = "?" if hints is None else ", ".join(suggested_issues(hints))
            table.update_cell(str(video), col, text, update_width=True)
        except Exception:  # the table was rebuilt meanwhile: the next reload shows it
            pass

    @on(DataTable.RowSelected)
    def open_video(self, event: DataTable.RowSelected) -> None:
        self.app.open_video(Path(str(event.row_key.value)))
