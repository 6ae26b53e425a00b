"""The labeler's widgets: the frame view, the loupe, the status bar."""

from __future__ import annotations

import collections
import sys
import textwrap

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual import events
from textual.filter import ANSIToTruecolor, LineFilter
from textual.geometry import Region
from textual.message import Message
from textual.strip import Strip
from textual.widget import Widget
from textual.widgets import Static

from ..core.errors import TuilabelError
from .graphics import Graphics
from .halfblock import StyleCache, pack_keys, strips_from_keys
from .overlay import (
    CONSENSUS,
    Fit,
    Neighbourhood,
    draw_cursor,
    draw_labels,
    draw_reference,
    frame_image,
    loupe_image,
    loupe_window,
    neighbourhood,
)
from .session import Session

MIN_COLS, MIN_ROWS = 40, 12
#: Graphics: the loupe's pixels per source pixel. Six: a source row is one sixel band, which
#: halves the loupe's bytes against four.
LOUPE_ZOOM_PX = 6
#: The frame view's own cache of frames as shown (at 160x45 half blocks ~150 KB a frame,
#: some 1,700 of them; at 1162x672 sixel 2.4 MB, ~100).
VIEW_CACHE_BYTES = 256 << 20


class ViewCache:
    """Least recently used entries, bounded by the bytes they hold."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.nbytes = 0
        self._items: collections.OrderedDict[object, tuple[object, int]] = collections.OrderedDict()

    def get(self, key: object):
        item = self._items.get(key)
        if item is None:
            return None
        self._items.move_to_end(key)
        return item[0]

    def put(self, key: object, value: object, nbytes: int) -> None:
        if nbytes > self.max_bytes:
            return
        old = self._items.pop(key, None)
        if old is not None:
            self.nbytes -= old[1]
        self._items[key] = (value, nbytes)
        self.nbytes += nbytes
        while self.nbytes > self.max_bytes:
            _, (_, n) = self._items.popitem(last=False)
            self.nbytes -= n

    def __len__(self) -> int:
        return len(self._items)


class PixelWidget(Widget):
    """A widget whose every segment carries a truecolor style of its own (pixels drawn as
    half blocks): Textual's ANSI-to-truecolor filter, which would walk all of them on every
    update to change nothing, is left out (the other filters, e.g. NO_COLOR, still apply)."""

    def get_line_filters(self) -> list[LineFilter]:
        return [f for f in super().get_line_filters() if not isinstance(f, ANSIToTruecolor)]


MESSAGE_STYLE = Style(color="#ffd75f")  # truecolor: no ANSI colour for the filter to map


def _message_strips(text: str, width: int, height: int, wrap: bool = False) -> list[Strip]:
    """``text`` centred on the middle row (``wrap``: in lines of ``width``, from there on)."""
    style = MESSAGE_STYLE
    words = textwrap.wrap(text, max(width, 1)) if wrap else [text]
    lines = [""] * (height // 2) + [line.center(width)[:width] for line in words]
    strips = [Strip([Segment(line.ljust(width)[:width], style)], width) for line in lines]
    blank = Strip([Segment(" " * width)], width)
    return strips + [blank] * (height - len(strips))


def _cells(pixel_rows: tuple[int, int]) -> tuple[int, int]:
    """The cell rows [a, b) covering pixel rows first..last."""
    return pixel_rows[0] // 2, pixel_rows[1] // 2 + 1


BLANK_STYLE = Style(bgcolor="#000000")


def _blank(width: int) -> Strip:
    return Strip([Segment(" " * width, BLANK_STYLE)], width)


def _text_written(r: Region, spans: list[tuple[int, int, int]] | None) -> bool:
    """Did a screen update (its (y, x1, x2) spans; None: the whole screen) write text into
    region ``r``'s cells?"""
    if spans is None:
        return True
    for y, x1, x2 in spans:
        if r.y <= y < r.y + r.height and x1 < r.x + r.width and x2 > r.x:
            return True
    return False


#: With the fine palette off (``fine_palette_seconds`` 0), how long a sixel frame sent as a
#: preview stays still before it is sent again at full resolution.
PREVIEW_STILL_SECONDS = 0.4


def graphics_px(view_h: int) -> int:
    """Overlay scale in graphics modes: about one half-block pixel's worth of lines."""
    return max(1, int(round(view_h / 240)))


def _pointer(event: events.MouseEvent) -> tuple[float, float]:
    """Where the pointer is, in cells from the widget's top left: fractional where the
    terminal reports the mouse in pixels (Textual's ``pointer_x``), else the cell."""
    return getattr(event, "pointer_x", event.x), getattr(event, "pointer_y", event.y)


class FrameView(PixelWidget):
    """The current frame, scaled to fit, with the labels drawn into its pixels.

    The frame with its overlays is rendered once per change of frame or labels; a cursor move
    re-renders only the rows the cursor left and entered. With a :class:`Graphics` layer
    (sixel, kitty) the cells stay blank and the picture, at the terminal's pixels, goes to the
    layer instead: a frame step sends one picture, a cursor move the cell rows it touched.
    """

    DEFAULT_CSS = "FrameView { width: 1fr; height: 1fr; }"

    def __init__(
        self,
        session: Session,
        style_cache: StyleCache,
        graphics: Graphics | None = None,
        **kw,
    ) -> None:
        super().__init__(**kw)
        self.session = session
        self.style_cache = style_cache
        self.graphics = graphics
        self._still_timer = None
        self._picture: np.ndarray | None = None  # graphics: base + cursor
        self.show_overlay = True
        self.message: str | None = None
        self._base: np.ndarray | None = None  # RGB view image with overlays, no cursor
        self._base_key: object = None
        self._strips: list[Strip] = []
        self._cursor_rows: tuple[int, int] | None = None
        #: The current frame at full size while it is in hand (None: drawn from ``views``).
        self.frame_bgr: np.ndarray | None = None
        self.near: Neighbourhood | None = None  # its source pixels around the cursor
        self.shown: int | None = None  # the frame those are of
        #: Frames as this view shows them, with their pixels around the cursor: stepping
        #: back draws from here, not from the decoder (at 4K the frame cache holds ~20).
        self.views = ViewCache(VIEW_CACHE_BYTES)

    def fit(self) -> Fit:
        if self.graphics is not None:
            view = self.graphics.pixel_size(self.size.width, self.size.height)
            return Fit(self.session.info.size_wh, view)
        return Fit(self.session.info.size_wh, (self.size.width, self.size.height * 2))

    @property
    def cell_wh(self) -> tuple[int, int]:
        """View pixels per cell, across and down."""
        return self.graphics.cell_wh if self.graphics is not None else (1, 2)

    @property
    def _px(self) -> int:
        g = self.graphics
        if g is None or g.renderer == "halfblock":
            return 1
        return graphics_px(self.fit().view_wh[1])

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
        if self.graphics is not None:
            self.show_picture()
        else:
            self.refresh()

    def move_cursor(self) -> None:
        """Only the cursor moved: refresh the rows it left and the rows it entered."""
        if self._base is None or self._cursor_rows is None or self._base_key != self._state_key():
            self.invalidate()
            return
        if self.graphics is not None:
            old = self._cursor_rows
            new = self._draw_cursor_px()
            ch = self.graphics.cell_wh[1]
            a, b = min(old[0], new[0]) // ch, max(old[1], new[1]) // ch + 1
            self.graphics.update_rows("frame", self._picture, (a, b), self._picture_key())
            self._restart_still_timer()
            return
        old = _cells(self._cursor_rows)
        new = _cells(self._draw_rows_with_cursor())
        for a, b in (old, new):
            self.refresh(Region(0, a, self.size.width, b - a))

    # ------------------------------------------------------------ graphics modes

    def show_picture(self, adaptive: bool = False, still: bool = False) -> None:
        """Graphics modes: (re)compose the picture if the state changed and queue it
        (``still``: at full resolution, not as a changing picture's preview)."""
        g = self.graphics
        assert g is not None
        w, h = self.size.width, self.size.height
        if w < MIN_COLS or h < MIN_ROWS:
            g.forget("frame")
            return
        key = self._state_key()
        if key != self._base_key or self._base is None:
            self._cursor_rows = None
            self._render_base()
            self._base_key = key
            self._draw_cursor_px()
        r = self.region
        covered = self._covered()
        if self.message:
            covered.append((r.x, r.y + h // 2, w, 1))
        assert self._picture is not None
        g.show(
            "frame",
            (r.x, r.y, r.width, r.height),
            self._picture,
            adaptive,
            covered,
            self._picture_key(),
            still=still,
        )
        if not (adaptive or still):
            self._restart_still_timer()
        self.app.call_after_refresh(self.app.flush_graphics)

    def _picture_key(self) -> object:
        """What the picture shows: the state and the cursor (kitty keeps pictures by it)."""
        return (self._base_key, tuple(np.round(self.session.cursor, 3)))

    def _draw_cursor_px(self) -> tuple[int, int]:
        """The picture = base + cursor; returns the pixel rows the cursor spans."""
        assert self._base is not None
        fit = self.fit()
        if self._cursor_rows is None:
            self._picture = self._base.copy()
        else:
            a, b = self._cursor_rows
            a, b = max(0, a), min(fit.view_wh[1], b + 1)
            self._picture[a:b] = self._base[a:b]
        span = draw_cursor(self._picture, fit, self.session.cursor, px=self._px)
        span = (max(0, span[0]), min(fit.view_wh[1] - 1, span[1]))
        self._cursor_rows = span
        return span

    def _covered(self) -> list[tuple[int, int, int, int]]:
        """Cells of the frame view under other widgets (notifications): left transparent."""
        out = []
        mine = self.region
        try:
            visible = self.screen._compositor.visible_widgets
        except AttributeError:  # a Textual without this map: nothing known to be on top
            return out
        ancestors = set(self.ancestors_with_self)
        for widget, (region, _clip) in visible.items():
            if widget in ancestors or not region.overlaps(mine):
                continue
            o = region.intersection(mine)
            out.append((o.x, o.y, o.width, o.height))
        return out

    def _restart_still_timer(self) -> None:
        if self._still_timer is not None:
            self._still_timer.stop()
            self._still_timer = None
        g = self.graphics
        if g is None or g.renderer != "sixel":
            return
        wait = self.session.settings.fine_palette_seconds
        if wait <= 0 and g.is_preview("frame"):  # no finer palette, but full resolution
            wait = PREVIEW_STILL_SECONDS
        if wait > 0:
            self._still_timer = self.set_timer(wait, self._still)

    class Still(Message):
        """The frame has been still for ``fine_palette_seconds``: the pictures beside it
        (the loupe) may go finer too."""

    class Pointer(Message):
        """The mouse over the frame: ``kind`` "down" (the left button pressed: ``xy`` the
        source pixel under it, None off the picture), "drag" (moved with it held), "up",
        or "wheel" (``step`` +1 down, -1 up)."""

        def __init__(self, kind: str, xy: np.ndarray | None = None, step: int = 0) -> None:
            super().__init__()
            self.kind, self.xy, self.step = kind, xy, step

        def can_replace(self, message: Message) -> bool:
            """A drag waiting behind another is dropped for it (each one commits an edit:
            where the screen falls behind the pointer, only the latest is drawn)."""
            return self.kind == "drag" and type(message) is type(self) and message.kind == "drag"

    def source_at(self, cx: float, cy: float) -> np.ndarray | None:
        """The source pixel under the pointer at (``cx``, ``cy``) cells from this view's top
        left: fractional where the terminal reports the mouse in pixels, else a cell's
        number (its middle is taken). None off the picture."""
        if float(cx).is_integer() and float(cy).is_integer():
            cx, cy = cx + 0.5, cy + 0.5
        fit = self.fit()
        cw, ch = self.cell_wh
        x, y = fit.to_source(np.array([cx * cw, cy * ch]))
        sw, sh = fit.source_wh
        if not (0 <= x <= sw and 0 <= y <= sh):
            return None
        return np.array([min(x, sw - 1.0), min(y, sh - 1.0)])

    def on_mouse_down(self, event: events.MouseDown) -> None:
        if event.button != 1:
            return
        event.stop()
        self.capture_mouse()
        self.post_message(self.Pointer("down", self.source_at(*_pointer(event))))

    def on_mouse_move(self, event: events.MouseMove) -> None:
        if self.app.mouse_captured is self:  # the button went down here and is held
            xy = self.source_at(*_pointer(event))
            if xy is not None:
                self.post_message(self.Pointer("drag", xy))

    def on_mouse_up(self, event: events.MouseUp) -> None:
        if self.app.mouse_captured is self:
            self.release_mouse()
            self.post_message(self.Pointer("up"))

    def on_mouse_scroll_down(self, event: events.MouseScrollDown) -> None:
        event.stop()
        self.post_message(self.Pointer("wheel", step=1))

    def on_mouse_scroll_up(self, event: events.MouseScrollUp) -> None:
        event.stop()
        self.post_message(self.Pointer("wheel", step=-1))

    def _still(self) -> None:
        """The frame has been still for a moment: the finer (adaptive) palette, or with
        ``fine_palette_seconds`` 0 the fixed one at full resolution (after a preview)."""
        self._still_timer = None
        if self.graphics is not None and self.graphics.renderer == "sixel" and self.is_mounted:
            if self.session.settings.fine_palette_seconds > 0:
                self.show_picture(adaptive=True)
                self.post_message(self.Still())
            else:
                self.show_picture(still=True)

    def text_written(self, spans: list[tuple[int, int, int]] | None) -> bool:
        return _text_written(self.region, spans)

    def on_resize(self) -> None:
        if self.graphics is not None:
            self.invalidate()

    def _render_base(self) -> None:
        s = self.session
        fit = self.fit()
        key = (s.frame, fit.source_wh, fit.view_wh)
        kept = self.views.get(key)
        self.shown = s.frame
        if kept is not None:  # seen at this size: no decode (a 4K frame takes 40 ms)
            self.frame_bgr = None
            small, self.near = kept
            img = small.copy()
        else:
            try:
                self.frame_bgr = s.source.read(s.frame)
                small = frame_image(self.frame_bgr, fit)
                self.near = neighbourhood(self.frame_bgr, s.cursor)
                self.views.put(key, (small, self.near), small.nbytes + self.near.pixels.nbytes)
                img = small.copy()
            except TuilabelError as e:  # a frame that cannot be read: shown, the app goes on
                self.frame_bgr, self.near = None, None
                img = np.zeros((fit.view_wh[1], fit.view_wh[0], 3), np.uint8)
                self.message = str(e)
        if self.show_overlay:
            lab = s.current()
            paths = [p.xy for p in lab.paths] if lab else []
            sel = (s.path_idx, s.grabbed) if s.grabbed is not None else None
            widths = [p.width for p in lab.paths] if lab else None
            layers = s.reference_layers()
            if layers:  # adjudication: A's and B's paths under the consensus, outlined
                draw_reference(img, fit, layers, s.shape, self._px)
            outline = CONSENSUS if layers else None
            draw_labels(img, fit, paths, s.shape, sel, s.path_idx, widths, self._px, outline)
        self._base = img
        if self.graphics is not None:
            return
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
            sw, sh = self.screen.size
            need = (sw - w + max(w, MIN_COLS), sh - h + max(h, MIN_ROWS))
            msg = f"terminal too small ({sw}x{sh}): the labeler needs at least {need[0]}x{need[1]}"
            return _message_strips(msg, w, h, wrap=True)[y] if y < h else Strip.blank(w)
        if self.graphics is not None:
            if self.message and y == h // 2:
                return _message_strips(self.message, w, h)[y]
            return _blank(w)
        key = self._state_key()
        if key != self._base_key or len(self._strips) != h:
            self._cursor_rows = None
            self._render_base()
            self._base_key = key
        return self._strips[y] if y < len(self._strips) else Strip.blank(w)


class Loupe(PixelWidget):
    """A magnified full-resolution crop around the cursor: placement exact to the pixel.

    In graphics modes its cells stay blank and the crop goes to the :class:`Graphics` layer
    at the terminal's pixels (each source pixel 6x6 of them)."""

    DEFAULT_CSS = "Loupe { width: 32; height: 3fr; max-height: 16; }"
    ZOOM = 2

    def __init__(
        self,
        session: Session,
        view: FrameView,
        style_cache: StyleCache,
        graphics: Graphics | None = None,
        **kw,
    ) -> None:
        super().__init__(**kw)
        self.session = session
        self.view = view
        self.style_cache = style_cache
        self.graphics = graphics
        self._strips: list[Strip] = []
        self._key: object = None
        self._image: np.ndarray | None = None

    def _loupe_image(self) -> np.ndarray | None:
        """The loupe's picture for the current state (cached by state)."""
        w, h = self.size.width, self.size.height
        if w == 0 or h == 0:
            return None
        s = self.session
        lab = s.current()
        key = (s.frame, tuple(np.round(s.cursor, 3)), lab, s.grabbed, w, h)
        if key != self._key or self._image is None:
            g = self.graphics
            if g is not None and g.renderer != "halfblock":
                view, zoom = g.pixel_size(w, h), LOUPE_ZOOM_PX
            else:
                view, zoom = (w, h * 2), self.ZOOM
            frame, near = self.view.frame_bgr, self.view.near
            if self.view.shown != s.frame:  # the view has not drawn this frame yet
                frame, near = None, None
            if (
                frame is not None
                or near is None
                or not near.holds(*loupe_window(s.cursor, view, zoom))
            ):
                near = None
                if frame is None:
                    try:
                        frame = s.source.read(s.frame)
                    except TuilabelError:  # the frame view reports it
                        return None
            self._key = key
            paths = [p.xy for p in lab.paths] if lab else []
            sel = (s.path_idx, s.grabbed) if s.grabbed is not None else None
            layers = s.reference_layers()
            self._image = loupe_image(frame, s.cursor, view, zoom, paths, sel, layers, near)
            if g is None:
                self._strips = strips_from_keys(pack_keys(self._image), self.style_cache)
        return self._image

    def on_resize(self) -> None:
        """Laid out (or resized): the picture for its new size. At start-up the screen asks
        for it before the loupe has a size; in kitty, where nothing else sends it again,
        the loupe stayed black until the first edit."""
        if self.graphics is not None:
            self.show_picture()
            self.app.call_after_refresh(self.app.flush_graphics)

    def show_picture(self, adaptive: bool = False) -> None:
        """Graphics modes: queue the loupe's picture (``adaptive``: in its own palette,
        sixel's finer one, once the view is still)."""
        g = self.graphics
        if g is None:
            return
        img = self._loupe_image()
        if img is None:
            g.forget("loupe")
            return
        r = self.region
        g.show("loupe", (r.x, r.y, r.width, r.height), img, adaptive)

    def text_written(self, spans: list[tuple[int, int, int]] | None) -> bool:
        return _text_written(self.region, spans)

    def render_line(self, y: int) -> Strip:
        w = self.size.width
        if self.graphics is not None:
            return _blank(w)
        if self._loupe_image() is None:
            return Strip.blank(w)

        return self._strips[y] if y < len(self._strips) else Strip.blank(w)


#: The status bar's rows (the state; the frame's flags and the last message), above the
#: footer's one: the frame view and the side panel have the screen's rows less these.
STATUS_ROWS = 2


def fit_fields(fields: list[tuple[int, str]], width: int, sep: str = " | ") -> str:
    """The fields' words joined by ``sep``, in their order, within ``width`` cells: where
    they do not all fit, the least needed go first (the highest rank; of equal ranks the
    rightmost), so a narrow terminal keeps the frame, the state and the keyframes rather
    than the first fields up to its edge. Fields of rank 0 always stay (the status bar cuts
    what is still too long at its edge)."""
    kept = [(rank, i, words) for i, (rank, words) in enumerate(fields) if words]

    def length(items) -> int:
        return sum(len(w) for _, _, w in items) + len(sep) * max(0, len(items) - 1)

    while length(kept) > width:
        drop = max((item for item in kept if item[0] > 0), default=None)
        if drop is None:
            break
        kept.remove(drop)
    return sep.join(w for _, _, w in kept)


class StatusBar(Static):
    """Two rows of plain text, the state and then the frame's suggestions and the last
    message, each cut at the screen's edge (never wrapped into the other); ``[tracked]``,
    file names and messages are shown as written, never read as markup. The first row's
    fields are fitted to the bar's width (:func:`fit_fields`), again when it changes."""

    DEFAULT_CSS = f"""
    StatusBar {{
        height: {STATUS_ROWS}; background: $panel; color: $text;
        text-wrap: nowrap; text-overflow: ellipsis;
    }}
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("markup", False)
        super().__init__(*args, **kwargs)
        self._fields: list[tuple[int, str]] = []
        self._second = ""

    def show(self, fields: list[tuple[int, str]], second: str) -> None:
        """The first row's ``(rank, words)`` fields (see :func:`fit_fields`) and the
        second row's words."""
        self._fields, self._second = fields, second
        self._show()

    def _show(self) -> None:
        # One cell of margin at each end, as the rows always had; before the first layout
        # (no width yet) every field, refitted on resize.
        width = max(1, self.size.width - 2) if self.size.width else sys.maxsize
        first = fit_fields(self._fields, width)
        self.update(f" {first}\n {self._second}")

    def on_resize(self) -> None:
        if self._fields:
            self._show()
