"""Images on the terminal beside Textual's text: where they go, when they are sent again.

Textual draws text; the frame view and the loupe leave their cells blank in graphics modes and
hand pictures (RGB at the terminal's pixels) to a :class:`Graphics` layer. The app writes what
the layer has queued inside the same synchronized update as the text (one write per frame: no
flicker), and queues a picture again whenever Textual has written text over its cells (a
notification, a closed dialog, a redraw): in sixel terminals text erases the pixels under it.

* sixel — encoded by :mod:`.sixel`; the fixed palette while the picture changes, the adaptive
  one once it has been still (:meth:`Graphics.show` with ``adaptive``). While it changes, a
  big picture goes as a preview of coarser pixels (:data:`.sixel.PREVIEW_SCALES`), the finest
  whose last picture kept within :data:`PREVIEW_BYTES` (a frame step at full-screen size
  stays as cheap as at 640x360). A cursor move sends only the cell rows it touched, at full
  resolution. Cells covered by other widgets (notifications) are left transparent so that
  their text stays readable.
* kitty — each picture under a fresh image id; the last few of each name are kept in the
  terminal by what they show, so stepping back to a frame places it again instead of
  re-sending it; older ids are deleted. Hidden while a dialog is up and placed again (not
  re-sent) when it closes.

The cursor is saved and restored around each picture, and pictures never reach the last row
(an image ending there scrolls xterm's screen).
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np

from . import kitty, sixel
from .halfblock import AnsiCells

Region = tuple[int, int, int, int]  # x, y, width, height in cells
KITTY_KEEP = 12  # pictures of each name kept in a kitty terminal (stepping back re-places)
#: Bytes a changing sixel picture may take (issue 10's budget for a 640x360 frame): over it,
#: the next one goes a preview scale coarser; under it by the :data:`PREVIEW_FINER` margin
#: (a scale finer costs up to ~1.45x the bytes), a scale finer.
PREVIEW_BYTES = 160 * 1024
PREVIEW_FINER = 1.5
#: The first preview scale of a picture size: the finest with at most this many blocks.
PREVIEW_PIXELS = 250_000


def _move(x: int, y: int) -> bytes:
    return b"\x1b[%d;%dH" % (y + 1, x + 1)


SAVE, RESTORE = b"\x1b7", b"\x1b8"


@dataclass
class _Picture:
    region: Region
    rgb: np.ndarray
    adaptive: bool
    image_id: int = 0
    covered: list[Region] | None = None


class Graphics:
    """The pictures of one screen, and the bytes that show them."""

    def __init__(
        self,
        renderer: str,
        cell_wh: tuple[int, int],
        max_wh: tuple[int, int] | None = None,
        colours: str = "truecolor",
    ) -> None:
        if renderer not in ("sixel", "kitty", "halfblock"):
            raise ValueError(f"graphics renderer {renderer!r}: expected sixel, kitty or halfblock")
        self.renderer = renderer
        self.cell_wh = (1, 2) if renderer == "halfblock" else cell_wh
        self.max_wh = max_wh
        self.cells = AnsiCells(colours) if renderer == "halfblock" else None
        self._pictures: dict[str, _Picture] = {}
        self._queue: list[bytes] = []
        self._next_id = 1000
        self._kept: dict[str, collections.OrderedDict[object, int]] = {}
        # name: (picture shape, scale of the last preview, scale of the next) by index
        self._preview: dict[str, tuple[tuple[int, int], int, int]] = {}
        self._preview_shown: dict[str, bool] = {}  # name: the picture sent is a preview
        self.hidden = False

    # --------------------------------------------------------------- pictures

    def pixel_size(self, cols: int, rows: int) -> tuple[int, int]:
        """Pixels of a picture for a region of ``cols`` x ``rows`` cells (no larger than the
        terminal draws: xterm's sixel images stop at 1000x1000 by default)."""
        w, h = cols * self.cell_wh[0], rows * self.cell_wh[1]
        if self.max_wh:
            w, h = min(w, self.max_wh[0]), min(h, self.max_wh[1])
        return w, h

    def show(
        self,
        name: str,
        region: Region,
        rgb: np.ndarray,
        adaptive: bool = False,
        covered: list[Region] | None = None,
        key: object = None,
        still: bool = False,
    ) -> None:
        """Queue ``rgb`` (the region's pixels) as the picture ``name``. ``key``: what the
        picture shows (kitty keeps the last :data:`KITTY_KEEP` pictures of each name in the
        terminal by id, and one shown again under the same key is placed, not re-sent).
        ``still`` (or ``adaptive``): the picture as it stays, at full resolution; otherwise a
        big sixel picture may go as a preview (:meth:`preview_scale` says)."""
        old = self._pictures.get(name)
        pic = _Picture(region, rgb, adaptive, covered=covered)
        self._pictures[name] = pic
        self._preview_shown[name] = False  # until a preview is sent
        if self.hidden:
            return
        if self.renderer == "kitty":
            self._kitty_show(name, pic, old, key)
        elif self.renderer == "halfblock":
            self._queue.append(self._halfblock(region, rgb, 0, covered))
        else:
            changing = None if still or adaptive else name
            self._queue.append(self._sixel(region, rgb, 0, adaptive, covered, name=changing))

    def _kitty_show(self, name: str, pic: _Picture, old: _Picture | None, key: object) -> None:
        kept = self._kept.setdefault(name, collections.OrderedDict())
        full_key = None if key is None else (key, pic.region, tuple(pic.covered or ()))
        x, y = pic.region[:2]
        if old is not None and old.image_id and old.image_id not in kept.values():
            self._queue.append(kitty.delete(old.image_id))
        elif old is not None and old.image_id:
            self._queue.append(kitty.hide(old.image_id))  # kept: off the screen, not freed
        if full_key is not None and full_key in kept:
            kept.move_to_end(full_key)
            pic.image_id = kept[full_key]
            self._queue.append(SAVE + _move(x, y) + kitty.place(pic.image_id) + RESTORE)
            return
        pic.image_id = self._next_id
        self._next_id += 1
        mask = self._mask(pic.region, pic.rgb.shape[:2], pic.covered)
        self._queue.append(
            SAVE + _move(x, y) + kitty.transmit(pic.image_id, pic.rgb, mask) + RESTORE
        )
        if full_key is not None:
            kept[full_key] = pic.image_id
            while len(kept) > KITTY_KEEP:
                _, gone = kept.popitem(last=False)
                self._queue.append(kitty.delete(gone))

    def update_rows(
        self, name: str, rgb: np.ndarray, rows: tuple[int, int], key: object = None
    ) -> None:
        """The picture changed in cell rows [a, b) only (a cursor move): send those."""
        pic = self._pictures.get(name)
        if pic is None:
            return
        if self.renderer == "kitty" or self.hidden:
            self.show(name, pic.region, rgb, False, pic.covered, key)
            return
        pic.rgb, pic.adaptive = rgb, False
        a, b = max(0, rows[0]), min(pic.region[3], rows[1])
        if a < b and self.renderer == "halfblock":
            self._queue.append(self._halfblock(pic.region, rgb, a, pic.covered, b))
        elif a < b:
            self._queue.append(self._sixel(pic.region, rgb, a, False, None, b))

    def forget(self, name: str) -> None:
        """No picture ``name`` any more (kitty: its images freed, kept ones too)."""
        pic = self._pictures.pop(name, None)
        if self.renderer != "kitty":
            return
        ids = set(self._kept.pop(name, {}).values())
        if pic is not None and pic.image_id:
            ids.add(pic.image_id)
        self._queue.extend(kitty.delete(i) for i in sorted(ids))

    def hide(self) -> None:
        """A dialog is up: pictures off (kitty) or left to be covered (sixel), none sent."""
        if self.hidden:
            return
        self.hidden = True
        self._queue.clear()
        if self.renderer == "kitty":
            for pic in self._pictures.values():
                if pic.image_id:
                    self._queue.append(kitty.hide(pic.image_id))

    def unhide(self) -> None:
        """The dialog closed: kitty's pictures placed again without re-sending (sixel's are
        sent again by their widgets, after the redraw that erased them)."""
        if not self.hidden:
            return
        self.hidden = False
        if self.renderer != "kitty":
            return  # the screen's redraw writes text over every picture: they are re-sent
        for name, pic in list(self._pictures.items()):
            if pic.image_id:
                x, y = pic.region[:2]
                self._queue.append(SAVE + _move(x, y) + kitty.place(pic.image_id) + RESTORE)
            else:  # changed while hidden: never sent
                self.show(name, pic.region, pic.rgb, pic.adaptive)

    def take(self) -> bytes:
        """Everything queued, in order; the queue emptied."""
        out = b"".join(self._queue)
        self._queue.clear()
        return out

    @property
    def pending(self) -> bool:
        return bool(self._queue)

    # --------------------------------------------------------------- encoding

    def _mask(
        self, region: Region, shape_hw: tuple[int, int], covered: list[Region] | None
    ) -> np.ndarray | None:
        """Pixels of ``region`` under other widgets (transparent in the picture)."""
        if not covered:
            return None
        cw, ch = self.cell_wh
        rx, ry, rw, rh = region
        mask = np.zeros(shape_hw, bool)
        for x, y, w, h in covered:
            x0, y0 = max(x, rx) - rx, max(y, ry) - ry
            x1, y1 = min(x + w, rx + rw) - rx, min(y + h, ry + rh) - ry
            if x0 < x1 and y0 < y1:
                mask[y0 * ch : y1 * ch, x0 * cw : x1 * cw] = True
        return mask if mask.any() else None

    def _halfblock(
        self,
        region: Region,
        rgb: np.ndarray,
        row_a: int,
        covered: list[Region] | None,
        row_b: int | None = None,
    ) -> bytes:
        assert self.cells is not None
        rx, ry, _, rh = region
        row_b = min(rh, rgb.shape[0] // 2) if row_b is None else row_b
        keys = self.cells.keys(rgb[2 * row_a : 2 * row_b])
        mask = self._mask(region, rgb.shape[:2], covered)
        skip = mask[2 * row_a : 2 * row_b : 2] if mask is not None else None
        rows = self.cells.rows(keys, skip)
        out = [SAVE]
        for i, text in enumerate(rows):
            out.append(_move(rx, ry + row_a + i))
            out.append(text.encode())
        out.append(RESTORE)
        return b"".join(out)

    def _sixel(
        self,
        region: Region,
        rgb: np.ndarray,
        row_a: int,
        adaptive: bool,
        covered: list[Region] | None,
        row_b: int | None = None,
        name: str | None = None,
    ) -> bytes:
        ch = self.cell_wh[1]
        rx, ry, _, rh = region
        row_b = rh if row_b is None else row_b
        part = rgb[row_a * ch : row_b * ch]
        mask = self._mask(region, rgb.shape[:2], covered)
        if mask is not None:
            mask = mask[row_a * ch : row_b * ch]
        if name is not None:
            data = self._sixel_preview(name, part, mask)
        else:
            data = sixel.encode_rgb(part, adaptive, mask)
        return SAVE + _move(rx, ry + row_a) + data + RESTORE

    def _sixel_preview(self, name: str, rgb: np.ndarray, mask: np.ndarray | None) -> bytes:
        """The changing picture ``name`` at its preview scale; the scale for the next one
        chosen by these bytes (pictures follow each other closely: a rate control)."""
        shape = rgb.shape[:2]
        known = self._preview.get(name)
        if known is None or known[0] != shape:
            blocks = [shape[0] * shape[1] / (fy * fx) for fy, fx in sixel.PREVIEW_SCALES]
            tier = next((i for i, n in enumerate(blocks) if n <= PREVIEW_PIXELS), 0)
        else:
            tier = known[2]
        data = sixel.encode_preview(rgb, sixel.PREVIEW_SCALES[tier], mask)
        self._preview_shown[name] = tier > 0
        after = tier
        if len(data) > PREVIEW_BYTES and tier + 1 < len(sixel.PREVIEW_SCALES):
            after += 1
        elif len(data) * PREVIEW_FINER < PREVIEW_BYTES and tier > 0:
            after -= 1
        self._preview[name] = (shape, tier, after)
        return data

    def preview_scale(self, name: str) -> tuple[int, int] | None:
        """The scale of the last changing picture ``name`` sent (None: none yet)."""
        known = self._preview.get(name)
        return None if known is None else sixel.PREVIEW_SCALES[known[1]]

    def is_preview(self, name: str) -> bool:
        """Whether the picture ``name`` on the screen is a preview (to be sent again, still,
        at full resolution)."""
        return self._preview_shown.get(name, False)
