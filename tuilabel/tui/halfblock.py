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
    q = (rgb >> 2).astype(np.int64)
    c = (q[..., 0] << 12) | (q[..., 1] << 6) | q[..., 2]
    return (c[0::2] << 18) | c[1::2]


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
