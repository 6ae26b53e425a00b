"""A plain sixel decoder for the tests: one character at a time, as the format reads
(DEC's VT330/VT340 manual), so that our array-wide encoder is checked by a different method
even where libsixel and ImageMagick are not installed."""

from __future__ import annotations

import re

import numpy as np


def decode(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(RGB (H, W, 3) uint8, written (H, W) bool) of one sixel image."""
    start = data.index(b"q") + 1
    end = data.index(b"\x1b\\", start)
    body = data[start:end].decode("ascii")
    m = re.match(r'"(\d+);(\d+);(\d+);(\d+)', body)
    assert m, "no raster attributes"
    w, h = int(m.group(3)), int(m.group(4))
    i = m.end()
    rgb = np.zeros((h + 6, w, 3), np.uint8)
    written = np.zeros((h + 6, w), bool)
    regs: dict[int, tuple[int, int, int]] = {}
    colour, x, y = 0, 0, 0
    while i < len(body):
        c = body[i]
        if c == "#":
            m = re.match(r"#(\d+)(?:;2;(\d+);(\d+);(\d+))?", body[i:])
            assert m
            n = int(m.group(1))
            if m.group(2) is not None:
                regs[n] = tuple((int(v) * 255 + 50) // 100 for v in m.group(2, 3, 4))
            else:
                colour = n
            i += m.end()
            continue
        if c == "$":
            x = 0
        elif c == "-":
            x, y = 0, y + 6
        elif c == "!":
            m = re.match(r"!(\d+)(.)", body[i:])
            assert m
            count, ch = int(m.group(1)), m.group(2)
            for _ in range(count):
                _put(rgb, written, x, y, ord(ch) - 63, regs[colour])
                x += 1
            i += m.end()
            continue
        elif "?" <= c <= "~":
            _put(rgb, written, x, y, ord(c) - 63, regs[colour])
            x += 1
        else:
            raise AssertionError(f"unexpected {c!r} at {i}")
        i += 1
    assert not written[h:].any(), "pixels written below the image"
    return rgb[:h], written[:h]


def _put(rgb, written, x, y, bits, colour) -> None:
    for r in range(6):
        if bits & (1 << r):
            assert x < rgb.shape[1], "pixel right of the image"
            rgb[y + r, x] = colour
            written[y + r, x] = True
