"""Unicode half-block rendering: two image pixels per terminal cell.

Each cell is ``▀`` with the top pixel as foreground and the bottom pixel as background. Colours
are quantised to 6 bits per channel (invisible at this resolution) so that runs of equal cells
merge into one segment and styles repeat; the style cache is bounded, because an unbounded one
makes Python's cyclic garbage collector stall for hundreds of milliseconds.
"""

from __future__ import annotations

import numpy as np
from rich.color import Color
from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip

HALF = "▀"
MAX_STYLES = 65536


class StyleCache:
    """Styles keyed by packed (fg, bg) 6-bit colours; both caches bounded in size."""

    def __init__(self, max_size: int = MAX_STYLES) -> None:
        self.max_size = max_size
        self._styles: dict[int, Style] = {}
        self._colors: dict[int, Color] = {}

    def __len__(self) -> int:
        return len(self._styles)

    def _color(self, c: int) -> Color:
        color = self._colors.get(c)
        if color is None:
            if len(self._colors) >= self.max_size:
                self._colors.clear()
            color = self._colors[c] = Color.from_rgb(*_unpack(c))
        return color

    def get(self, key: int) -> Style:
        style = self._styles.get(key)
        if style is None:
            if len(self._styles) >= self.max_size:
                self._styles.clear()
            style = Style.from_color(self._color(key >> 18), self._color(key & 0x3FFFF))
            self._styles[key] = style
        return style


def _unpack(c: int) -> tuple[int, int, int]:
    # 6 bits per channel back to 8, centred in the quantisation step.
    return (((c >> 12) & 63) << 2) | 2, (((c >> 6) & 63) << 2) | 2, ((c & 63) << 2) | 2


def pack_keys(rgb: np.ndarray) -> np.ndarray:
    """(2R, C, 3) uint8 RGB -> (R, C) int64 keys of (top, bottom) quantised colours."""
    if rgb.shape[0] % 2:
        rgb = np.concatenate([rgb, rgb[-1:]], axis=0)
    c = _pack6(rgb)
    return (c[0::2] << 18) | c[1::2]


def _pack6(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 RGB -> int64 colours of 6 bits a channel (see :func:`_unpack`)."""
    q = (rgb >> 2).astype(np.int64)
    return (q[..., 0] << 12) | (q[..., 1] << 6) | q[..., 2]


def strips_from_keys(keys: np.ndarray, cache: StyleCache) -> list[Strip]:
    """One Strip per row of keys, runs of equal cells merged into one segment."""
    strips = []
    width = keys.shape[1]
    get = cache.get
    for row in keys:
        cuts = np.flatnonzero(row[1:] != row[:-1]) + 1
        starts = [0, *cuts.tolist()]
        ends = [*cuts.tolist(), width]
        vals = row[starts].tolist()
        segs = [Segment(HALF * (e - s), get(v)) for s, e, v in zip(starts, ends, vals, strict=True)]
        strips.append(Strip(segs, width))
    return strips


def render_rgb(rgb: np.ndarray, cache: StyleCache) -> list[Strip]:
    """Half-block strips of an RGB image whose height is twice the rows wanted."""
    return strips_from_keys(pack_keys(rgb), cache)


# ------------------------------------------------------------------ direct escape codes
#
# Textual's compositor turns every segment into a Style and back into escape codes; for a
# frame of thousands of colour runs that is most of a frame step's time. Where the app runs
# in a real terminal, the frame view's cells are written directly instead (the graphics layer,
# renderer "halfblock"): runs of equal cells cut with numpy, one cached SGR string per colour
# pair, only the half that changed when one colour goes on.

CUBE = np.array([0, 95, 135, 175, 215, 255])


def xterm256(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 RGB -> the nearest of xterm's 256 colours (cube 16..231, greys
    232..255), as int."""
    v = rgb.astype(np.int32)
    cube_i = np.abs(v[..., None] - CUBE).argmin(axis=-1)  # (..., 3)
    cube = CUBE[cube_i]
    d_cube = ((v - cube) ** 2).sum(axis=-1)
    grey_i = np.clip((v.mean(axis=-1) - 8 + 5) // 10, 0, 23).astype(np.int32)
    grey = 8 + 10 * grey_i
    d_grey = ((v - grey[..., None]) ** 2).sum(axis=-1)
    idx = 16 + 36 * cube_i[..., 0] + 6 * cube_i[..., 1] + cube_i[..., 2]
    return np.where(d_grey < d_cube, 232 + grey_i, idx)


class AnsiCells:
    """Half-block rows as escape codes, truecolor (6 bits a channel, as the strips) or xterm
    256 colours; a bounded cache of SGR strings."""

    def __init__(self, colours: str = "truecolor", max_size: int = MAX_STYLES) -> None:
        if colours not in ("truecolor", "256"):
            raise ValueError(f"colours {colours!r}: expected truecolor or 256")
        self.colours = colours
        self.max_size = max_size
        self._sgr: dict[tuple[int, int, int], str] = {}

    def keys(self, rgb: np.ndarray) -> np.ndarray:
        """(2R, C, 3) -> (R, C) int64 keys: (top << 24) | bottom colour codes."""
        if rgb.shape[0] % 2:
            rgb = np.concatenate([rgb, rgb[-1:]], axis=0)
        if self.colours == "256":
            c = xterm256(rgb).astype(np.int64)
        else:
            c = _pack6(rgb)
        return (c[0::2] << 24) | c[1::2]

    def _code(self, c: int, ground: int) -> str:
        if self.colours == "256":
            return f"{ground};5;{c}"
        r, g, b = _unpack(c)
        return f"{ground};2;{r};{g};{b}"

    def _codes(self, colours: np.ndarray, ground: int) -> list[str]:
        """The SGR parameters of each colour (cached by colour: colours repeat)."""
        cache = self._sgr
        uniq, inv = np.unique(colours, return_inverse=True)
        names = []
        for c in uniq.tolist():
            k = (c, ground)
            code = cache.get(k)
            if code is None:
                if len(cache) >= self.max_size:
                    cache.clear()
                code = cache[k] = self._code(c, ground)
            names.append(code)
        return [names[i] for i in inv.tolist()]

    def rows(self, keys: np.ndarray, skip: np.ndarray | None = None) -> list[str]:
        """Each row's text (no cursor positioning); cells where ``skip`` is true are stepped
        over (cursor forward), not written. A run sets only the colour that changed."""
        h, width = keys.shape
        if h == 0 or width == 0:
            return [""] * h
        change = np.ones(keys.shape, bool)
        change[:, 1:] = keys[:, 1:] != keys[:, :-1]
        if skip is not None:
            change[:, 1:] |= skip[:, 1:] != skip[:, :-1]
        ys, xs = np.nonzero(change)  # run starts, row by row
        ends = np.append(xs[1:], width)
        ends[np.append(ys[1:] != ys[:-1], True)] = width
        lengths = ends - xs
        vals = keys[ys, xs]
        top, bottom = vals >> 24, vals & 0xFFFFFF
        skipped = skip[ys, xs] if skip is not None else np.zeros(len(xs), bool)
        # Colours in force before each run: the previous written run's in the same row.
        first = xs == 0
        prev_top = np.where(first, -1, np.roll(top, 1))
        prev_bottom = np.where(first, -1, np.roll(bottom, 1))
        if skipped.any():  # a skipped run writes nothing: carry the colours across it
            idx = np.where(~skipped, np.arange(len(xs)), -1)
            idx = np.maximum.accumulate(idx)
            row_start = np.maximum.accumulate(np.where(first, np.arange(len(xs)), 0))
            last = np.roll(idx, 1)
            valid = ~first & (last >= row_start)
            prev_top = np.where(valid, top[np.maximum(last, 0)], -1)
            prev_bottom = np.where(valid, bottom[np.maximum(last, 0)], -1)
        fg = self._codes(top, 38)
        bg = self._codes(bottom, 48)
        need_fg = (top != prev_top).tolist()
        need_bg = (bottom != prev_bottom).tolist()
        out = [[] for _ in range(h)]
        for y, n, f, b, nf, nb, sk in zip(
            ys.tolist(),
            lengths.tolist(),
            fg,
            bg,
            need_fg,
            need_bg,
            skipped.tolist(),
            strict=True,
        ):
            parts = out[y]
            if sk:
                parts.append(f"\x1b[{n}C")
                continue
            if nf and nb:
                parts.append(f"\x1b[{f};{b}m")
            elif nf:
                parts.append(f"\x1b[{f}m")
            elif nb:
                parts.append(f"\x1b[{b}m")
            parts.append(HALF * n)
        return ["".join(parts) + "\x1b[0m" for parts in out]
