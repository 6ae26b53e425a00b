"""The labeler's widgets: the frame view, the loupe, the status bar."""

from __future__ import annotations

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual.filter import ANSIToTruecolor, LineFilter
from textual.geometry import Region
from textual.strip import Strip
from textual.widget import Widget
from textual.widgets import Static

from ..core.errors import TuilabelError
from .halfblock import StyleCache, pack_keys, strips_from_keys
from .overlay import Fit, draw_cursor, draw_labels, frame_image, loupe_image
from .session import Session

MIN_COLS, MIN_ROWS = 40, 12


class PixelWidget(Widget):
    """A widget whose every segment carries a truecolor style of its own (pixels drawn as
    half blocks): Textual's ANSI-to-truecolor filter, which would walk all of them on every
    update to change nothing, is left out (the other filters, e.g. NO_COLOR, still apply)."""

    def get_line_filters(self) -> list[LineFilter]:
        return [f for f in super().get_line_filters() if not isinstance(f, ANSIToTruecolor)]


MESSAGE_STYLE = Style(color="#ffd75f")  # truecolor: no ANSI colour for the filter to map


def _message_strips(text: str, width: int, height: int) -> list[Strip]:
    style = MESSAGE_STYLE
    lines = [""] * (height // 2) + [text.center(width)[:width]]
    strips = [Strip([Segment(line.ljust(width)[:width], style)], width) for line in lines]
    blank = Strip([Segment(" " * width)], width)
    return strips + [blank] * (height - len(strips))


def _cells(pixel_rows: tuple[int, int]) -> tuple[int, int]:
    """The cell rows [a, b) covering pixel rows first..last."""
    return pixel_rows[0] // 2, pixel_rows[1] // 2 + 1


class FrameView(PixelWidget):
    """The current frame, scaled to fit, with the labels drawn into its pixels.

    The frame with its overlays is rendered once per change of frame or labels; a cursor move
    re-renders only the rows the cursor left and entered.
    """

    DEFAULT_CSS = "FrameView { width: 1fr; height: 1fr; }"

    def __init__(self, session: Session, style_cache: StyleCache, **kw) -> None:
        super().__init__(**kw)
        self.session = session
        self.style_cache = style_cache
        self.show_overlay = True
        self.message: str | None = None
        self._base: np.ndarray | None = None  # RGB view image with overlays, no cursor
        self._base_key: object = None
        self._strips: list[Strip] = []
        self._cursor_rows: tuple[int, int] | None = None
        self.frame_bgr: np.ndarray | None = None

    def fit(self) -> Fit:
        return Fit(self.session.info.size_wh, (self.size.width, self.size.height * 2))

    def _state_key(self) -> object:
        s = self.session
        lab = s.current()
        sel = (s.path_idx, s.grabbed) if s.grabbed is not None else None
        return (
            s.frame,
            id(lab),
            lab,
            sel,
            s.shape.max_width,
            self.show_overlay,
            tuple(self.size),
            self.message,
        )

    def invalidate(self) -> None:
        """Frame or labels changed: render everything on the next refresh."""
        self._base_key = None
        self.refresh()

    def move_cursor(self) -> None:
        """Only the cursor moved: refresh the rows it left and the rows it entered."""
        if self._base is None or self._cursor_rows is None or self._base_key != self._state_key():
            self.refresh()
            return
        old = _cells(self._cursor_rows)
        new = _cells(self._draw_rows_with_cursor())
        for a, b in (old, new):
            self.refresh(Region(0, a, self.size.width, b - a))

    def _render_base(self) -> None:
        s = self.session
        fit = self.fit()
        try:
            self.frame_bgr = s.source.read(s.frame)
            img = frame_image(self.frame_bgr, fit)
        except TuilabelError as e:  # a frame that cannot be read: shown, the app goes on
            self.frame_bgr = None
            img = np.zeros((fit.view_wh[1], fit.view_wh[0], 3), np.uint8)
            self.message = str(e)
        if self.show_overlay:
            lab = s.current()
            paths = [p.xy for p in lab.paths] if lab else []
            sel = (s.path_idx, s.grabbed) if s.grabbed is not None else None
            widths = [p.width for p in lab.paths] if lab else None
            draw_labels(img, fit, paths, s.shape, sel, s.path_idx, widths)
        self._base = img
        keys = pack_keys(img)
        self._strips = strips_from_keys(keys, self.style_cache)
        self._draw_rows_with_cursor()

    def _draw_rows_with_cursor(self) -> tuple[int, int]:
        """Restore the rows the cursor was on, draw it anew; returns its pixel rows."""
        assert self._base is not None
        if self._cursor_rows is not None:
            a, b = _cells(self._cursor_rows)
            self._strips[a:b] = strips_from_keys(
                pack_keys(self._base[2 * a : 2 * b]), self.style_cache
            )
        fit = self.fit()
        y = int(round(fit.to_view(self.session.cursor)[1]))
        span = (max(0, y - 3), min(fit.view_wh[1] - 1, y + 3))
        a, b = _cells(span)
        rows = self._base[2 * a : 2 * b].copy()
        draw_cursor(rows, fit, self.session.cursor, y_offset=2 * a)
        self._strips[a:b] = strips_from_keys(pack_keys(rows), self.style_cache)
        self._cursor_rows = span
        return span

    def render_line(self, y: int) -> Strip:
        w, h = self.size.width, self.size.height
        if w < MIN_COLS or h < MIN_ROWS:
            if y == 0:
                self._base_key = None
            msg = f"terminal too small: need at least {MIN_COLS}x{MIN_ROWS} for the frame"
            return _message_strips(msg, w, h)[y] if y < h else Strip.blank(w)
        key = self._state_key()
        if key != self._base_key or len(self._strips) != h:
            self._cursor_rows = None
            self._render_base()
            self._base_key = key
        return self._strips[y] if y < len(self._strips) else Strip.blank(w)


class Loupe(PixelWidget):
    """A magnified full-resolution crop around the cursor: placement exact to the pixel."""

    DEFAULT_CSS = "Loupe { width: 32; height: 16; }"
    ZOOM = 2

    def __init__(self, session: Session, view: FrameView, style_cache: StyleCache, **kw) -> None:
        super().__init__(**kw)
        self.session = session
        self.view = view
        self.style_cache = style_cache
        self._strips: list[Strip] = []
        self._key: object = None

    def render_line(self, y: int) -> Strip:
        w, h = self.size.width, self.size.height
        s = self.session
        lab = s.current()
        key = (s.frame, tuple(np.round(s.cursor, 3)), lab, s.grabbed, w, h)
        if key != self._key:
            self._key = key
            frame = self.view.frame_bgr
            if frame is None:
                try:
                    frame = s.source.read(s.frame)
                except TuilabelError:  # the frame view reports it
                    return Strip.blank(w)
            paths = [p.xy for p in lab.paths] if lab else []
            sel = (s.path_idx, s.grabbed) if s.grabbed is not None else None
            img = loupe_image(frame, s.cursor, (w, h * 2), self.ZOOM, paths, sel)
            self._strips = strips_from_keys(pack_keys(img), self.style_cache)
        return self._strips[y] if y < len(self._strips) else Strip.blank(w)


class StatusBar(Static):
    """One line of plain text: ``[tracked]``, file names and messages are shown as written,
    never read as markup."""

    DEFAULT_CSS = "StatusBar { height: 1; background: $panel; color: $text; }"

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("markup", False)
        super().__init__(*args, **kwargs)
