"""Sixel images from RGB arrays: our own encoder, array-wide (no Python loop per run).

A sixel image is a DCS string: colour registers (``#n;2;r;g;b`` in percent), then the picture in
bands of six pixel rows; within a band, one line per colour present (``#n`` then one character
per column whose six bits say which of the band's rows have that colour, ``$`` back to the band's
start), ``-`` to the next band. Runs of one character are written ``!count c``.

Here every step is done for all bands and colours at once: each column of a band yields one
character per colour it holds, these are ordered by (band, colour line, column), and the runs
are cut, measured and written as rows of a token table with numpy. Two palettes:

* :func:`fixed_palette` — 6x6x6 levels (0, 51, …, 255 per channel): quantising is arithmetic,
  decoders reproduce the colours exactly (20 % of 255 is 51), ~15–20 ms at 640x360. Used while
  stepping or playing; for a big picture as a preview of coarser pixels
  (:func:`encode_preview`, blocks of :data:`PREVIEW_SCALES`), encoded at the cost of the
  smaller image.
* :func:`adaptive_indices` — up to 255 colours chosen for the image by Pillow's quantiser, no
  banding in the sky; slower and ~2–3x the bytes. Used once the frame has been still a moment.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

DCS = b"\x1bP0;1;0q"  # aspect 1:1 (P1=0 with raster attributes), P2=1: unset pixels untouched
ST = b"\x1b\\"
LEVELS = 6
STEP = 51  # 255 / (LEVELS - 1)


def fixed_palette() -> np.ndarray:
    """The 216 colours of the 6x6x6 cube, (216, 3) uint8 RGB, index r*36 + g*6 + b."""
    lv = np.arange(LEVELS, dtype=np.uint8) * STEP
    r, g, b = np.meshgrid(lv, lv, lv, indexing="ij")
    return np.stack([r.ravel(), g.ravel(), b.ravel()], axis=1)


FIXED = fixed_palette()


def fixed_indices(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (H, W) uint8 indices into :data:`FIXED` (nearest level)."""
    q = (rgb.astype(np.uint16) * (LEVELS - 1) + 127) // 255  # round(v / 51), exact ints
    return (q[..., 0] * 36 + q[..., 1] * 6 + q[..., 2]).astype(np.uint8)


def representable(palette: np.ndarray) -> np.ndarray:
    """The colours a decoder shows for ``palette``: sixel colours are whole percents."""
    pct = _percent(palette)
    return ((pct * 255 + 50) // 100).astype(np.uint8)  # decoders round half up


def _percent(palette: np.ndarray) -> np.ndarray:
    return (palette.astype(np.int64) * 100 + 127) // 255


def adaptive_indices(rgb: np.ndarray, colours: int = 255) -> tuple[np.ndarray, np.ndarray]:
    """Pillow's fast-octree palette for this image: ((H, W) uint8 indices, (K, 3) palette)."""
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgb), "RGB")
    q = img.quantize(colors=colours, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    idx = np.asarray(q, dtype=np.uint8)
    pal = np.asarray(q.getpalette()[: 3 * colours], dtype=np.uint8).reshape(-1, 3)
    k = int(idx.max()) + 1
    return idx, pal[:k]


def encode(
    indices: np.ndarray,
    palette: np.ndarray,
    transparent: np.ndarray | None = None,
    xscale: int = 1,
    width: int | None = None,
    yscale: int = 1,
    height: int | None = None,
) -> bytes:
    """The sixel string of an indexed image ((H, W) uint8 into ``palette`` (K, 3) uint8 RGB).

    The image is drawn from the cursor's cell; its height is rounded up to whole bands only in
    the decoder's bookkeeping (raster attributes give the exact size, and no pixel is written
    below it). Pixels where ``transparent`` (H, W) is true are not written at all: what the
    terminal shows there (text over the image) stays.

    ``xscale``: each column of ``indices`` is that many pixels wide in the picture, which is
    ``width`` pixels wide (default ``W * xscale``; the last column is cut to fit): a picture
    whose pixels come in horizontal pairs or triples is encoded at the cost of its narrow
    version, its runs written longer. ``yscale`` (1, 2, 3 or 6) and ``height`` likewise for
    rows: each row of ``indices`` sets that many bits of a sixel character. ``transparent``
    is per entry of ``indices``.

    The work is proportional to the characters written, not to bands x colours x width: each
    column of a band yields one character per colour it holds (an *entry*), the entries are
    ordered by (band, colour line, column) with one 16-bit radix sort, and runs are cut from
    neighbouring entries."""
    idx = np.asarray(indices)
    h, w = idx.shape
    k = len(palette)
    out_w = w * xscale if width is None else width
    out_h = h * yscale if height is None else height
    if w and not (w - 1) * xscale < out_w <= w * xscale:
        raise ValueError(f"width {out_w}: expected {(w - 1) * xscale + 1}..{w * xscale}")
    if 6 % yscale or h and not (h - 1) * yscale < out_h <= h * yscale:
        raise ValueError(
            f"yscale {yscale}, height {out_h}: expected 1, 2, 3 or 6, and "
            f"{(h - 1) * yscale + 1}..{h * yscale}"
        )
    if h == 0 or w == 0:
        return DCS + b'"1;1;0;0' + ST
    per = 6 // yscale  # rows of ``indices`` per band
    bands = -(-out_h // 6)
    pad = bands * per - h
    ok = np.ones((h, w), bool) if transparent is None else ~np.asarray(transparent, bool)
    if pad:  # pad rows are written by no colour
        idx = np.concatenate([idx, np.zeros((pad, w), idx.dtype)])
        ok = np.concatenate([ok, np.zeros((pad, w), bool)])
    col = idx.reshape(bands, per, w)
    okb = ok.reshape(bands, per, w)
    bit = [np.uint8(((1 << yscale) - 1) << (r * yscale)) for r in range(per)]
    # Row r of a band opens an entry where its colour is not in an earlier row of that column;
    # the entry's character has the bits of every row of that column in that colour.
    same = {
        (r, q): okb[:, r] & okb[:, q] & (col[:, r] == col[:, q])
        for r in range(per)
        for q in range(r + 1, per)
    }
    opens = np.empty((bands, w, per), bool)
    chars = np.zeros((bands, w, per), np.uint8)
    for r in range(per):
        first = okb[:, r].copy()
        bits = okb[:, r] * bit[r]
        for q in range(per):
            if q < r:
                first &= ~same[q, r]
            elif q > r:
                bits |= same[r, q] * bit[q]
        opens[:, :, r] = first
        chars[:, :, r] = bits
    if bands * 6 > out_h:  # the last band's bits below the picture
        chars[-1] &= np.uint8((1 << (out_h - 6 * (bands - 1))) - 1)
    pos = np.flatnonzero(opens)
    e_char = chars.reshape(-1)[pos]
    e_band = pos // (w * per)
    e_x = (pos // per) % w
    e_colour = col.transpose(0, 2, 1).reshape(-1)[pos]  # (band, x, row) order, as ``pos``
    # Colour lines of each band, most pixels first: a later line paints over an earlier one,
    # so the band's commonest colour may set every pixel of its band and be one long run
    # (the pixels of other colours are painted again by their own lines).
    e_key = e_band * k + e_colour
    counts = np.bincount(e_key, weights=_POPCOUNT[e_char], minlength=bands * k)
    counts = counts.reshape(bands, k)
    order = np.argsort(-counts, axis=1, kind="stable")
    n_present = (counts > 0).sum(axis=1)
    g = int(n_present.sum())
    if g == 0:
        return DCS + f'"1;1;{out_w};{out_h}'.encode() + ST
    rank_of = np.empty_like(order)
    np.put_along_axis(rank_of, order, np.broadcast_to(np.arange(k), (bands, k)), axis=1)
    band_start = np.concatenate([[0], np.cumsum(n_present)[:-1]])
    band = np.repeat(np.arange(bands), n_present)
    colour = order[band, np.arange(g) - band_start[band]]  # each line's colour, drawn in order
    e_gid = (band_start[:, None] + rank_of).reshape(-1)[e_key]  # (band, colour) -> line
    rest = e_gid != band_start[e_band]  # the band's first line is written whole (below)
    valid = np.zeros((bands, w), np.uint8)
    for r in range(per):
        valid |= okb[:, r] * bit[r]
    if bands * 6 > out_h:
        valid[-1] &= np.uint8((1 << (out_h - 6 * (bands - 1))) - 1)
    fb, fx = np.nonzero((valid > 0) & (n_present > 0)[:, None])
    a_gid = np.concatenate([band_start[fb], e_gid[rest]])
    a_x = np.concatenate([fx, e_x[rest]])
    a_char = np.concatenate([valid[fb, fx], e_char[rest]]) + np.uint8(63)
    srt = np.argsort(a_gid.astype(np.uint16 if g < 65536 else np.int64), kind="stable")
    a_gid, a_x, a_char = a_gid[srt], a_x[srt], a_char[srt]
    # Runs: a new one where the line, the character or the column's contiguity changes; a
    # gap before an entry is a run of '?' (empty), and nothing after a line's last entry.
    m = len(a_gid)
    line_start = np.ones(m, bool)
    line_start[1:] = a_gid[1:] != a_gid[:-1]
    gap = a_x.copy()
    gap[1:] -= np.where(line_start[1:], 0, a_x[:-1] + 1)
    cut = line_start | (gap > 0)
    cut[1:] |= a_char[1:] != a_char[:-1]
    rs = np.flatnonzero(cut)
    r_len = np.diff(np.append(rs, m))
    r_end = a_x[rs] + r_len  # column after the run
    r_len = r_len * xscale - np.where(r_end == w, w * xscale - out_w, 0)  # in pixels
    # The string is a sequence of tokens, each a row of at most 7 bytes: per line its colour
    # ("#c"), a gap and a run per run (a gap may be empty), its end ('$', or '-' after the
    # band's last line). Line i's rows start at 2 * (i + runs before it).
    n_runs = len(rs)
    tokens = np.zeros((2 * g + 2 * n_runs, TOKEN), np.uint8)
    lengths = np.zeros(2 * g + 2 * n_runs, np.int64)
    runs_before = np.searchsorted(a_gid[rs], np.arange(g + 1))
    head_row = 2 * (np.arange(g) + runs_before[:-1])
    tokens[head_row] = _HEAD_TABLE[colour]
    lengths[head_row] = _HEAD_LENGTHS[colour]
    end_of_band = np.ones(g, bool)
    end_of_band[:-1] = band[1:] != band[:-1]
    end_row = 2 * (np.arange(g) + runs_before[1:]) + 1
    tokens[end_row, 0] = np.where(end_of_band, ord("-"), ord("$"))
    lengths[end_row] = 1
    gap_row = 2 * (a_gid[rs] + np.arange(n_runs)) + 1
    r_gap = gap[rs] * xscale
    has_gap = r_gap > 0
    _put_runs(tokens, lengths, gap_row[has_gap], r_gap[has_gap], np.uint8(63))
    _put_runs(tokens, lengths, gap_row + 1, r_len, a_char[rs])
    body = tokens[np.arange(TOKEN) < lengths[:, None]].tobytes()
    written = np.flatnonzero(n_present)
    if len(written) < bands:  # bands with nothing to write (transparent): '-' still moves down
        parts = body.split(b"-")[:-1]  # '-' ends each written band and is nowhere else
        steps = np.diff(np.append(written, written[-1] + 1))
        body = b"-" * int(written[0]) + b"".join(
            p + b"-" * int(n) for p, n in zip(parts, steps, strict=True)
        )
    pct = _percent(palette)
    regs = "".join(f"#{i};2;{r};{gg};{b}" for i, (r, gg, b) in enumerate(pct.tolist()))
    head = DCS + f'"1;1;{out_w};{out_h}'.encode() + regs.encode()
    return head + body + ST


_POPCOUNT = np.array([bin(i).count("1") for i in range(128)], np.float64)
TOKEN = 7  # bytes of a token row: "!" + up to 5 digits + the character


@functools.lru_cache(maxsize=4)
def _run_table(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Runs of 0..size-1 characters: their bytes with 0 where the character goes, (size,
    TOKEN) uint8, and their lengths."""
    table = np.zeros((size, TOKEN), np.uint8)
    lengths = np.zeros(size, np.int64)
    for n in range(size):
        text = b"\0" * n if n <= 3 else b"!%d\0" % n
        table[n, : len(text)] = np.frombuffer(text, np.uint8)
        lengths[n] = len(text)
    return table, lengths


def _put_runs(
    tokens: np.ndarray, lengths: np.ndarray, rows: np.ndarray, length: np.ndarray, char
) -> None:
    """Runs of ``char`` (one, or one per run), ``length`` long, as the tokens ``rows``:
    written out up to 3 long, else ``!n c`` (bytes past a token's length are not read)."""
    size = 1 << max(10, int(length.max(initial=0)).bit_length())
    table, n_bytes = _run_table(size)
    text = table[length]
    char = np.asarray(char, np.uint8)
    tokens[rows] = np.where(text == 0, char[..., None], text)
    lengths[rows] = n_bytes[length]


_HEADS = [b"#%d" % c for c in range(256)]
_HEAD_TABLE = np.array([list(h.ljust(TOKEN, b"\0")) for h in _HEADS], np.uint8)
_HEAD_LENGTHS = np.array([len(h) for h in _HEADS], np.int64)


def encode_rgb(
    rgb: np.ndarray, adaptive: bool = False, transparent: np.ndarray | None = None
) -> bytes:
    """Sixel string of an (H, W, 3) uint8 RGB image: fixed palette, or adaptive."""
    if adaptive:
        idx, pal = adaptive_indices(rgb)
        return encode(idx, pal, transparent)
    return encode(fixed_indices(rgb), FIXED, transparent)


#: Preview resolutions, finest first: (rows, columns) of picture pixels per preview pixel.
#: Row counts divide a band's six rows, so a preview pixel never straddles two bands.
PREVIEW_SCALES = ((1, 1), (2, 1), (2, 2), (3, 2), (3, 3), (6, 3), (6, 6))


def _preview_indices(rgb: np.ndarray, scale: tuple[int, int]) -> np.ndarray:
    """Fixed-palette indices of ``rgb`` averaged over blocks of ``scale`` pixels, one per
    block: ((H / rows), (W / columns)) rounded up, edge blocks filled out with the edge."""
    fy, fx = scale
    h, w = rgb.shape[:2]
    sh, sw = -(-h // fy), -(-w // fx)
    if (sh * fy, sw * fx) != (h, w):
        rgb = np.pad(rgb, ((0, sh * fy - h), (0, sw * fx - w), (0, 0)), mode="edge")
    small = cv2.resize(rgb, (sw, sh), interpolation=cv2.INTER_AREA)  # exact block means
    return fixed_indices(small)


def encode_preview(
    rgb: np.ndarray, scale: tuple[int, int], transparent: np.ndarray | None = None
) -> bytes:
    """Fixed palette at a coarser resolution, the picture's size unchanged: each block of
    ``scale`` (rows, columns) pixels in its mean colour. Fewer colours per band and longer
    runs: the bytes and the encoding time of a big picture while it changes."""
    if tuple(scale) == (1, 1):
        return encode(fixed_indices(rgb), FIXED, transparent)
    fy, fx = scale
    h, w = rgb.shape[:2]
    small = _preview_indices(rgb, scale)
    if transparent is not None:  # the mask is per pixel: encode at full resolution
        full = np.repeat(np.repeat(small, fy, axis=0), fx, axis=1)[:h, :w]
        return encode(full, FIXED, transparent)
    return encode(small, FIXED, xscale=fx, width=w, yscale=fy, height=h)


def shown_preview(rgb: np.ndarray, scale: tuple[int, int]) -> np.ndarray:
    """What a decoder shows for ``encode_preview(rgb, scale)``."""
    fy, fx = scale
    h, w = rgb.shape[:2]
    idx = np.repeat(np.repeat(_preview_indices(rgb, scale), fy, axis=0), fx, axis=1)
    return FIXED[idx[:h, :w]]


def shown_fixed(rgb: np.ndarray) -> np.ndarray:
    """What a decoder shows for ``encode_rgb(rgb)``: each pixel at its fixed-palette colour."""
    return FIXED[fixed_indices(rgb)]
