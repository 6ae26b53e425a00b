"""Drawing the labels into a downsampled frame (before it becomes half-block cells).

Everything is drawn into the pixels — the path polygon as a translucent tint, the centre line,
the numbered points, the horizon row and the cursor — so that it moves with the image and
needs no separate text layer. Pure numpy/OpenCV: no UI here.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from ..core.geometry import PathShape, rasterize

TINT = np.array([255, 64, 160], np.float32)  # RGB, magenta: rare in forests
#: Each path's line colour, by path number (RGB): the first white, as ever.
PATH_COLOURS = (
    (255, 255, 255),
    (90, 230, 255),
    (255, 170, 60),
    (150, 255, 110),
    (255, 120, 200),
    (200, 160, 255),
    (255, 255, 120),
    (120, 255, 220),
)


def path_colour(p_idx: int) -> tuple[int, int, int]:
    return PATH_COLOURS[p_idx % len(PATH_COLOURS)]


POINT = (255, 220, 0)
SELECTED = (0, 255, 255)
CURSOR = (255, 40, 40)
HORIZON = (120, 200, 255)
#: Adjudication: annotator A's paths, B's, and the consensus polygon's outline (RGB).
A_COLOUR = (255, 80, 80)
B_COLOUR = (70, 150, 255)
CONSENSUS = (170, 255, 60)

# A 3x5 pixel font for point numbers (rows top to bottom, 3 bits each).
_DIGITS = {
    "0": (7, 5, 5, 5, 7),
    "1": (2, 6, 2, 2, 7),
    "2": (7, 1, 7, 4, 7),
    "3": (7, 1, 7, 1, 7),
    "4": (5, 5, 7, 1, 1),
    "5": (7, 4, 7, 1, 7),
    "6": (7, 4, 7, 5, 7),
    "7": (7, 1, 2, 2, 2),
    "8": (7, 5, 7, 5, 7),
    "9": (7, 5, 7, 1, 7),
}


@dataclass(frozen=True)
class Fit:
    """How a source frame maps into a view of ``view_wh`` pixels (aspect ratio kept)."""

    source_wh: tuple[int, int]
    view_wh: tuple[int, int]

    @property
    def scale(self) -> float:
        sw, sh = self.source_wh
        vw, vh = self.view_wh
        return min(vw / sw, vh / sh)

    @property
    def image_wh(self) -> tuple[int, int]:
        sw, sh = self.source_wh
        s = self.scale
        return max(1, int(round(sw * s))), max(2, int(round(sh * s)) // 2 * 2)

    @property
    def offset(self) -> tuple[int, int]:
        """Top-left of the image in the view (y even, so that cells split cleanly)."""
        vw, vh = self.view_wh
        iw, ih = self.image_wh
        return (vw - iw) // 2, ((vh - ih) // 2) // 2 * 2

    def to_view(self, xy: np.ndarray) -> np.ndarray:
        """Source pixel coordinates -> view pixel coordinates (continuous)."""
        sx = self.image_wh[0] / self.source_wh[0]
        sy = self.image_wh[1] / self.source_wh[1]
        ox, oy = self.offset
        xy = np.asarray(xy, float)
        return np.stack([xy[..., 0] * sx + ox, xy[..., 1] * sy + oy], axis=-1)

    def to_source(self, xy: np.ndarray) -> np.ndarray:
        """View pixel coordinates -> source pixel coordinates (continuous): the inverse of
        :meth:`to_view`."""
        sx = self.image_wh[0] / self.source_wh[0]
        sy = self.image_wh[1] / self.source_wh[1]
        ox, oy = self.offset
        xy = np.asarray(xy, float)
        return np.stack([(xy[..., 0] - ox) / sx, (xy[..., 1] - oy) / sy], axis=-1)


def draw_digit(img: np.ndarray, text: str, x: int, y: int, colour, px: int = 1) -> None:
    """``text``'s digits in the 3x5 font, each font pixel ``px`` x ``px`` image pixels."""
    h, w = img.shape[:2]
    for ci, ch in enumerate(text):
        rows = _DIGITS.get(ch)
        if rows is None:
            continue
        for ry, bits in enumerate(rows):
            for rx in range(3):
                if bits & (4 >> rx):
                    x0, y0 = x + (ci * 4 + rx) * px, y + ry * px
                    x1, y1 = min(w, x0 + px), min(h, y0 + px)
                    if x1 > max(0, x0) and y1 > max(0, y0):
                        img[max(0, y0) : y1, max(0, x0) : x1] = colour


def frame_image(frame_bgr: np.ndarray, fit: Fit) -> np.ndarray:
    """The frame resized into the view (RGB), letterboxed in black. Area averaging where it
    shrinks by 2x or more (half blocks: every source pixel counts); bilinear above that (a
    full-screen sixel or kitty picture, nearly the source's size: the same look, 5x faster)."""
    vw, vh = fit.view_wh
    iw, ih = fit.image_wh
    ox, oy = fit.offset
    out = np.zeros((vh, vw, 3), np.uint8)
    shrink = iw <= frame_bgr.shape[1] // 2
    how = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    small = cv2.resize(frame_bgr, (iw, ih), interpolation=how)
    out[oy : oy + ih, ox : ox + iw] = cv2.cvtColor(small, cv2.COLOR_BGR2RGB)
    return out


def draw_labels(
    img: np.ndarray,
    fit: Fit,
    paths_xy: list[np.ndarray],
    shape: PathShape,
    selected: tuple[int, int] | None = None,
    active_path: int = 0,
    widths: list[float | None] | None = None,
    px: int = 1,
    outline: tuple[int, int, int] | None = None,
) -> None:
    """Tint, centre lines, numbered points and the horizon, drawn into ``img`` in place.

    Every path's polygon (at its own width, where ``widths`` gives one) is tinted once, as
    their union (``outline``: drawn round in that colour instead, over the tints of
    :func:`draw_reference`); each line in its own colour (:data:`PATH_COLOURS`); the active
    path's points numbered. ``px`` scales lines, dots and digits (graphics modes draw at the
    terminal's pixels, several per half-block pixel)."""
    iw, ih = fit.image_wh
    ox, oy = fit.offset
    if paths_xy:
        mask = _union_mask(paths_xy, widths, shape, (iw, ih))
        region = img[oy : oy + ih, ox : ox + iw]
        if outline is None:
            sel = region[mask].astype(np.float32)
            region[mask] = (sel * 0.6 + TINT * 0.4).astype(np.uint8)
        else:
            contours, _ = cv2.findContours(
                mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
            )
            cv2.drawContours(region, contours, -1, outline, px)
    hy = int(round(fit.to_view(np.array([0.0, shape.horizon]))[1]))
    img[hy : hy + px, ox : ox + iw : 3 * px] = HORIZON
    for p_idx, pts in enumerate(paths_xy):
        if len(pts) == 0:
            continue
        v = fit.to_view(pts)
        vi = np.round(v).astype(np.int32)
        for a, b in zip(vi[:-1], vi[1:], strict=True):
            cv2.line(
                img, tuple(int(c) for c in a), tuple(int(c) for c in b), path_colour(p_idx), px
            )
        for i, (x, y) in enumerate(vi):
            is_sel = selected == (p_idx, i)
            colour = SELECTED if is_sel else (POINT if p_idx == active_path else path_colour(p_idx))
            cv2.circle(img, (int(x), int(y)), (2 if is_sel else 1) * px, colour, -1)
            if p_idx == active_path:
                draw_digit(img, str(i), int(x) + 3 * px, int(y) - 6 * px, colour, px)


def _union_mask(paths_xy, widths, shape: PathShape, image_wh: tuple[int, int]) -> np.ndarray:
    """The union of the paths' polygons (each at its own width, where it has one)."""
    mask = np.zeros((image_wh[1], image_wh[0]), bool)
    for k, pts in enumerate(paths_xy):
        if len(pts) == 0:
            continue
        w = widths[k] if widths is not None and k < len(widths) else None
        own = shape if not w else replace(shape, max_width=float(w))
        mask |= rasterize([pts], own, out_wh=image_wh) > 0
    return mask


@dataclass(frozen=True)
class Layer:
    """Another annotator's paths of the frame, drawn under the ones being edited."""

    paths_xy: list[np.ndarray]
    widths: list[float | None]
    colour: tuple[int, int, int]


def draw_reference(img: np.ndarray, fit: Fit, layers: list[Layer], shape: PathShape,
                   px: int = 1) -> None:  # fmt: skip
    """Each layer's polygons tinted in its colour (where two overlap, their mix) and its
    centre lines and points in that colour, into ``img`` in place."""
    iw, ih = fit.image_wh
    ox, oy = fit.offset
    region = img[oy : oy + ih, ox : ox + iw]
    masks = [_union_mask(layer.paths_xy, layer.widths, shape, (iw, ih)) for layer in layers]
    tint = np.zeros(region.shape, np.float32)
    count = np.zeros(region.shape[:2], np.float32)
    for layer, mask in zip(layers, masks, strict=True):
        tint[mask] += np.array(layer.colour, np.float32)
        count[mask] += 1
    hit = count > 0
    mix = tint[hit] / count[hit, None]
    region[hit] = (region[hit].astype(np.float32) * 0.55 + mix * 0.45).astype(np.uint8)
    for layer in layers:
        for pts in layer.paths_xy:
            if len(pts) == 0:
                continue
            vi = np.round(fit.to_view(pts)).astype(np.int32)
            cv2.polylines(img, [vi.reshape(-1, 1, 2)], False, layer.colour, px)
            for x, y in vi:
                cv2.circle(img, (int(x), int(y)), px, layer.colour, -1)


def draw_cursor(
    img: np.ndarray, fit: Fit, cursor_xy: np.ndarray, y_offset: int = 0, px: int = 1
) -> tuple[int, int]:
    """A small cross at the cursor, into ``img`` (view rows from ``y_offset`` on); returns
    the view rows it spans (first, last). ``px`` scales its arms (not its centre pixel, which
    stays on the cursor's exact view pixel)."""
    x, y = np.round(fit.to_view(np.asarray(cursor_xy, float))).astype(int)
    y -= y_offset
    h, w = img.shape[:2]
    arm = (-3 * px, -2 * px + (px > 1), 2 * px - (px > 1), 3 * px)
    lo, hi = arm[0], arm[-1]
    for dx in [d for d in range(lo, hi + 1) if d <= arm[1] or d >= arm[2]]:
        if 0 <= x + dx < w and 0 <= y < h:
            img[y, x + dx] = CURSOR
    for dy in [d for d in range(lo, hi + 1) if d <= arm[1] or d >= arm[2]]:
        if 0 <= x < w and 0 <= y + dy < h:
            img[y + dy, x] = CURSOR
    if 0 <= x < w and 0 <= y < h:
        img[y, x] = CURSOR
    return y_offset + y - hi, y_offset + y + hi


def loupe_window(
    cursor_xy: np.ndarray, view_wh: tuple[int, int], zoom: int
) -> tuple[int, int, int, int]:
    """The source pixels a loupe of ``view_wh`` at ``zoom`` shows: (x0, y0, width, height)."""
    vw, vh = view_wh
    cw, ch = -(-vw // zoom), -(-vh // zoom)
    cx, cy = int(np.floor(cursor_xy[0])), int(np.floor(cursor_xy[1]))
    return cx - cw // 2, cy - ch // 2, cw, ch


#: Source pixels kept around the cursor with each frame's view: enough for the loupe to
#: follow the cursor this far without the frame being decoded again.
NEAR_PX = 96


@dataclass(frozen=True)
class Neighbourhood:
    """A frame's source pixels around a spot (those of the frame inside ``origin`` ..
    ``origin`` + their size), and the frame's size."""

    pixels: np.ndarray
    origin: tuple[int, int]
    frame_wh: tuple[int, int]

    def holds(self, x0: int, y0: int, cw: int, ch: int) -> bool:
        """Whether the window's pixels inside the frame are all here."""
        w, h = self.frame_wh
        ox, oy = self.origin
        ph, pw = self.pixels.shape[:2]
        sx0, sy0, sx1, sy1 = max(0, x0), max(0, y0), min(w, x0 + cw), min(h, y0 + ch)
        if sx0 >= sx1 or sy0 >= sy1:
            return True  # nothing of the frame in it
        return ox <= sx0 and oy <= sy0 and sx1 <= ox + pw and sy1 <= oy + ph


def neighbourhood(frame_bgr: np.ndarray, at_xy: np.ndarray, radius: int = NEAR_PX) -> Neighbourhood:
    """The frame's pixels within ``radius`` of ``at_xy`` (a copy: the frame may go)."""
    h, w = frame_bgr.shape[:2]
    cx, cy = int(np.floor(at_xy[0])), int(np.floor(at_xy[1]))
    x0, y0 = max(0, cx - radius), max(0, cy - radius)
    x1, y1 = min(w, cx + radius), min(h, cy + radius)
    x1, y1 = max(x1, x0), max(y1, y0)
    return Neighbourhood(frame_bgr[y0:y1, x0:x1].copy(), (x0, y0), (w, h))


def loupe_image(
    frame_bgr: np.ndarray,
    cursor_xy: np.ndarray,
    view_wh: tuple[int, int],
    zoom: int,
    paths_xy: list[np.ndarray],
    selected: tuple[int, int] | None,
    layers: list[Layer] = (),
    near: Neighbourhood | None = None,
) -> np.ndarray:
    """A magnified full-resolution crop centred on the cursor (RGB, ``view_wh`` pixels).

    ``zoom`` view pixels per source pixel; the cursor's source pixel is outlined, points
    are marked at their exact (sub-pixel) positions. ``near`` instead of the frame (None):
    source pixels kept around the cursor (:func:`neighbourhood`), which must hold the
    loupe's window (:func:`Neighbourhood.holds`).
    """
    vw, vh = view_wh
    x0, y0, cw, ch = loupe_window(cursor_xy, view_wh, zoom)
    cx, cy = int(np.floor(cursor_xy[0])), int(np.floor(cursor_xy[1]))
    if near is not None:
        pixels, (ox, oy), (w, h) = near.pixels, near.origin, near.frame_wh
    else:
        pixels, (ox, oy) = frame_bgr, (0, 0)
        h, w = frame_bgr.shape[:2]
    crop = np.zeros((ch, cw, 3), np.uint8)
    sx0, sy0, sx1, sy1 = max(0, x0), max(0, y0), min(w, x0 + cw), min(h, y0 + ch)
    if sx0 < sx1 and sy0 < sy1:
        crop[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = pixels[
            sy0 - oy : sy1 - oy, sx0 - ox : sx1 - ox
        ]
    big = cv2.resize(crop, (cw * zoom, ch * zoom), interpolation=cv2.INTER_NEAREST)
    big = cv2.cvtColor(big, cv2.COLOR_BGR2RGB)[:vh, :vw].copy()

    def to_loupe(p):
        return (np.asarray(p, float) - (x0, y0)) * zoom

    for layer in layers:  # other annotators' lines, under the ones being edited
        for pts in layer.paths_xy:
            if len(pts):
                v = np.round(to_loupe(pts)).astype(np.int32)
                cv2.polylines(big, [v.reshape(-1, 1, 2)], False, layer.colour, 1)
                for x, y in v:
                    cv2.circle(big, (int(x), int(y)), 2, layer.colour, 1)
    for p_idx, pts in enumerate(paths_xy):
        if len(pts) == 0:
            continue
        v = np.round(to_loupe(pts)).astype(int)
        for a, b in zip(v[:-1], v[1:], strict=True):
            cv2.line(big, tuple(int(c) for c in a), tuple(int(c) for c in b), path_colour(p_idx), 1)
        for i, (x, y) in enumerate(v):
            colour = SELECTED if selected == (p_idx, i) else POINT
            cv2.circle(big, (int(x), int(y)), 2, colour, -1)
    # The cursor's source pixel, outlined.
    px, py = (cx - x0) * zoom, (cy - y0) * zoom
    cv2.rectangle(big, (px - 1, py - 1), (px + zoom, py + zoom), CURSOR, 1)
    return big
