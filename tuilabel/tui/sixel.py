"""Sixel images from RGB arrays: our own encoder, array-wide (no Python loop per run).

A sixel image is a DCS string: colour registers (``#n;2;r;g;b`` in percent), then the picture in
bands of six pixel rows; within a band, one line per colour present (``#n`` then one character
per column whose six bits say which of the band's rows have that colour, ``$`` back to the band's
start), ``-`` to the next band. Runs of one character are written ``!count c``.

Here every step is done for all bands and colours at once: a pixel's (band, colour) is its
group, each group's characters are one row of a dense array, and the runs of that array are cut,
measured and written with numpy. Two palettes:

* :func:`fixed_palette` — 6x6x6 levels (0, 51, …, 255 per channel): quantising is arithmetic,
  decoders reproduce the colours exactly (20 % of 255 is 51), ~15–20 ms at 640x360. Used while
  stepping or playing.
* :func:`adaptive_indices` — up to 255 colours chosen for the image by Pillow's quantiser, no
  banding in the sky; slower and ~2–3x the bytes. Used once the frame has been still a moment.
"""

from __future__ import annotations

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


def _digits(n: np.ndarray) -> np.ndarray:
    """How many decimal digits each positive int has."""
    d = np.ones(n.shape, np.int64)
    for p in (10, 100, 1000, 10000, 100000):
        d += n >= p
    return d


def _write_numbers(out: np.ndarray, pos: np.ndarray, n: np.ndarray, nd: np.ndarray) -> None:
    """Write decimal ``n`` (nd digits each) at byte offsets ``pos`` of ``out``."""
    for k in range(int(nd.max(initial=0))):
        m = nd > k
        p = 10 ** (nd[m] - 1 - k)
        out[pos[m] + k] = 48 + (n[m] // p) % 10


def encode(
    indices: np.ndarray,
    palette: np.ndarray,
    transparent: np.ndarray | None = None,
    fill: bool = True,
) -> bytes:
    """The sixel string of an indexed image ((H, W) uint8 into ``palette`` (K, 3) uint8 RGB).

    The image is drawn from the cursor's cell; its height is rounded up to whole bands only in
    the decoder's bookkeeping (raster attributes give the exact size, and no pixel is written
    below it). Pixels where ``transparent`` (H, W) is true are not written at all: what the
    terminal shows there (text over the image) stays."""
    idx = np.asarray(indices)
    h, w = idx.shape
    k = len(palette)
    if h == 0 or w == 0:
        return DCS + b'"1;1;0;0' + ST
    bands = -(-h // 6)
    # Group of every pixel: band * K + colour. Pad rows belong to no group (key -1).
    rows = np.arange(bands * 6)
    key = np.full((bands * 6, w), -1, np.int64)
    key[:h] = (rows[:h, None] // 6) * k + idx
    if transparent is not None:
        key[:h][transparent] = -1
    # Groups in each band ordered by how many pixels they paint, most first: a later line
    # paints over an earlier one, so an earlier line may also set the bits of pixels that a
    # later line paints (``fill``), which turns its gaps into long runs (the band's most
    # common colour becomes one run across the width).
    used = key[:h].ravel()
    counts = np.bincount(used[used >= 0], minlength=bands * k).reshape(bands, k)
    order = np.argsort(-counts, axis=1, kind="stable")  # colours of each band by rank
    n_present = (counts > 0).sum(axis=1)
    rank_of = np.empty_like(order)
    np.put_along_axis(rank_of, order, np.broadcast_to(np.arange(k), (bands, k)), axis=1)
    band_start = np.concatenate([[0], np.cumsum(n_present)[:-1]])
    gid_of = (band_start[:, None] + rank_of).ravel()  # (band, colour) -> group index
    g = int(n_present.sum())
    if g == 0:
        return DCS + f'"1;1;{w};{h}'.encode() + ST
    band = np.repeat(np.arange(bands), n_present)
    rank_g = np.arange(g) - band_start[band]
    keys = band * k + order[band, rank_g]  # each group's (band, colour), in drawing order
    chars = np.zeros((g, w), np.uint8)
    xs = np.arange(w)
    for r in range(6):
        kr = key[r::6]  # (bands, W): row r of every band
        ok = kr >= 0
        gi = gid_of[kr[ok]]
        chars[gi, np.broadcast_to(xs, kr.shape)[ok]] |= np.uint8(1 << r)
    if fill:  # the band's commonest colour paints every pixel of its band: one run
        valid = np.zeros((bands, w), np.uint8)
        for r in range(6):
            valid |= ((key[r::6] >= 0) << r).astype(np.uint8)
        has = n_present > 0
        chars[band_start[has]] = valid[has]
    # Trailing empty columns of a group are not written ('$' returns to the band's start).
    nz = chars > 0
    last = w - 1 - np.argmax(nz[:, ::-1], axis=1)
    chars += 63
    chars[xs[None, :] > last[:, None]] = 0
    flat = chars.ravel()
    n = flat.size
    change = np.ones(n, bool)
    change[1:] = flat[1:] != flat[:-1]
    change[::w] = True  # a run never crosses into the next group
    starts = np.flatnonzero(change)
    lengths = np.diff(np.append(starts, n))
    values = flat[starts]
    keep = values != 0
    starts, lengths, values = starts[keep], lengths[keep], values[keep]
    run_group = starts // w
    long_ = lengths > 3
    nd_len = _digits(lengths)
    run_bytes = np.where(long_, 2 + nd_len, lengths)
    colour = keys % k
    band = keys // k
    nd_col = _digits(np.maximum(colour, 1))
    head_bytes = 1 + nd_col  # "#c"
    # Per group: header, its runs, one terminator ('$', or '-' after the band's last colour).
    group_run_bytes = np.bincount(run_group, weights=run_bytes, minlength=g).astype(np.int64)
    group_bytes = head_bytes + group_run_bytes + 1
    group_start = np.concatenate([[0], np.cumsum(group_bytes)[:-1]])
    total = int(group_bytes.sum())
    out = np.zeros(total, np.uint8)
    out[group_start] = ord("#")
    _write_numbers(out, group_start + 1, colour, nd_col)
    end_of_band = np.ones(g, bool)
    end_of_band[:-1] = band[1:] != band[:-1]
    out[group_start + group_bytes - 1] = np.where(end_of_band, ord("-"), ord("$"))
    # Runs: offset = group's start + header + bytes of the earlier runs of the same group.
    cum = np.cumsum(run_bytes) - run_bytes
    first_run = np.searchsorted(run_group, np.arange(g))
    run_pos = group_start[run_group] + head_bytes[run_group] + cum - cum[first_run[run_group]]
    short = ~long_
    sp, sl, sv = run_pos[short], lengths[short], values[short]
    rep_pos = np.repeat(sp, sl) + (np.arange(int(sl.sum())) - np.repeat(np.cumsum(sl) - sl, sl))
    out[rep_pos] = np.repeat(sv, sl)
    lp, ll, lv, lnd = run_pos[long_], lengths[long_], values[long_], nd_len[long_]
    out[lp] = ord("!")
    _write_numbers(out, lp + 1, ll, lnd)
    out[lp + 1 + lnd] = lv
    pct = _percent(palette)
    regs = "".join(f"#{i};2;{r};{gg};{b}" for i, (r, gg, b) in enumerate(pct.tolist()))
    head = DCS + f'"1;1;{w};{h}'.encode() + regs.encode()
    return head + out.tobytes() + ST


def encode_rgb(
    rgb: np.ndarray, adaptive: bool = False, transparent: np.ndarray | None = None
) -> bytes:
    """Sixel string of an (H, W, 3) uint8 RGB image: fixed palette, or adaptive."""
    if adaptive:
        idx, pal = adaptive_indices(rgb)
        return encode(idx, pal, transparent)
    return encode(fixed_indices(rgb), FIXED, transparent)


def shown_fixed(rgb: np.ndarray) -> np.ndarray:
    """What a decoder shows for ``encode_rgb(rgb)``: each pixel at its fixed-palette colour."""
    return FIXED[fixed_indices(rgb)]
