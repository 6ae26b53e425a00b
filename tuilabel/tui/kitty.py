"""The kitty graphics protocol: images sent once under an id, placed, deleted.

An image goes as ``ESC _ G <keys> ; <base64 payload> ESC \\`` in chunks of at most 4096
payload bytes (``m=1`` on every chunk but the last). We send zlib-compressed raw pixels
(``f=24`` RGB, or ``f=32`` RGBA when some pixels must stay transparent), ``q=2`` so that the
terminal never answers, ``C=1`` so that the cursor stays where it was. Pictures lie above the
text (z-index 0), over cells the app leaves blank; cells another widget covers (a
notification over the frame) are sent transparent. Not below it (a negative z-index): a real
kitty (0.26, Mesa's software OpenGL) then drew every cell with a background of its own in
dark red and left old glyphs under new ones.
"""

from __future__ import annotations

import base64
import zlib

import numpy as np

CHUNK = 4096


def _apc(keys: str, payload: bytes = b"") -> bytes:
    return b"\x1b_G" + keys.encode() + (b";" + payload if payload else b"") + b"\x1b\\"


def transmit(
    image_id: int, rgb: np.ndarray, transparent: np.ndarray | None = None, level: int = 1
) -> bytes:
    """Send ``rgb`` (H, W, 3) uint8 as image ``image_id`` and show it at the cursor."""
    h, w = rgb.shape[:2]
    if transparent is not None and transparent.any():
        alpha = np.where(transparent, 0, 255).astype(np.uint8)
        pixels, fmt = np.dstack([rgb, alpha]), 32
    else:
        pixels, fmt = rgb, 24
    data = base64.standard_b64encode(zlib.compress(np.ascontiguousarray(pixels).tobytes(), level))
    chunks = [data[i : i + CHUNK] for i in range(0, len(data), CHUNK)] or [b""]
    first = f"a=T,f={fmt},o=z,s={w},v={h},i={image_id},p=1,q=2,C=1"
    out = []
    for n, chunk in enumerate(chunks):
        more = 1 if n < len(chunks) - 1 else 0
        keys = f"{first},m={more}" if n == 0 else f"m={more}"
        out.append(_apc(keys, chunk))
    return b"".join(out)


def place(image_id: int) -> bytes:
    """Show again, at the cursor, an image the terminal keeps."""
    return _apc(f"a=p,i={image_id},p=1,q=2,C=1")


def hide(image_id: int) -> bytes:
    """Take the image's placements off the screen; the terminal keeps its data."""
    return _apc(f"a=d,d=i,i={image_id},q=2")


def delete(image_id: int) -> bytes:
    """Remove the image and free its data."""
    return _apc(f"a=d,d=I,i={image_id},q=2")


def decode(data: bytes) -> tuple[dict[str, str], np.ndarray]:
    """The keys and pixels of one image sent by :func:`transmit` (for tests and tools):
    (keys of the first chunk, (H, W, C) uint8)."""
    keys: dict[str, str] = {}
    payload = b""
    for part in data.split(b"\x1b\\"):
        at = part.find(b"\x1b_G")
        if at < 0:
            continue
        head, _, body = part[at + 3 :].partition(b";")
        kv = dict(item.split("=", 1) for item in head.decode().split(","))
        if not keys:
            keys = kv
        payload += body
    raw = zlib.decompress(base64.standard_b64decode(payload))
    w, h, c = int(keys["s"]), int(keys["v"]), int(keys["f"]) // 8
    return keys, np.frombuffer(raw, np.uint8).reshape(h, w, c)
