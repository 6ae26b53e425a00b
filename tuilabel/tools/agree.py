"""Inter-rater agreement (IoU per frame) and the width sweep with its knee."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.agreement import PathMatch, frame_areas, match_paths
from ..core.errors import TuilabelError
from ..core.geometry import REF_SIZE_WH, PathShape
from ..core.labels import Labels, csv_rows, read_text_file
from ..core.store import load_labels
from ..core.values import BadValue, number, show
from .pairs import Pair, find_video, video_key, video_size
from .plots import new_axes, save_figure


@dataclass
class VideoAgreement:
    key: str
    size_wh: tuple[int, int]
    horizon: float
    frames: np.ndarray  # frame indices compared
    area_a: np.ndarray  # (F, W)
    area_b: np.ndarray
    inter: np.ndarray
    iou: np.ndarray  # (F, W), NaN where skipped
    notes: list[str] = field(default_factory=list)  # for the user: journals read, healed
    #: With per_path: for each width, every frame's pairing of A's paths with B's
    #: (frame, PathMatch), frames where only one annotator labeled included.
    per_path: list[list[tuple[int, PathMatch]]] | None = None

    def path_iou(self, width_idx: int = 0) -> tuple[float, int, int, int]:
        """(mean IoU over the paired paths, pairs, A's and B's unpaired paths)."""
        assert self.per_path is not None
        return path_summary([m for _, m in self.per_path[width_idx]])


def path_summary(matches: Sequence[PathMatch]) -> tuple[float, int, int, int]:
    """(mean IoU over the paired paths, pairs, A's and B's unpaired paths)."""
    paired = [m.iou for m in matches if m.a is not None and m.b is not None]
    mean = float(np.mean(paired)) if paired else float("nan")
    lone_a = sum(1 for m in matches if m.b is None)
    lone_b = sum(1 for m in matches if m.a is None)
    return mean, len(paired), lone_a, lone_b


def _frames(la: Labels, lb: Labels) -> list[int]:
    """Frames compared: labeled by either annotator (one without a label scores 0)."""
    return sorted(set(la.frames) | set(lb.frames))


def load_pair(pair: Pair, size: tuple[int, int] | None, horizon: float | None):
    # The video beside either file (pair.key may name it by its path below a folder).
    video = find_video(video_key(pair.a), [pair.a.parent, pair.b.parent])
    size_wh = video_size(video, size or REF_SIZE_WH)  # the video's own size when found
    (la, na), (lb, nb) = load_labels(pair.a, size_wh), load_labels(pair.b, size_wh)
    if horizon is not None and not 0 <= horizon < size_wh[1]:
        raise TuilabelError(
            f"--horizon {horizon:g}: expected a row of the {size_wh[0]}x{size_wh[1]} frame "
            f"(0..{size_wh[1] - 1})"
        )
    hz = horizon if horizon is not None else PathShape.for_size(size_wh).horizon
    return la, lb, size_wh, hz, na + nb


def agree_pair(
    pair: Pair,
    widths: Sequence[float],
    size: tuple[int, int] | None = None,
    horizon: float | None = None,
    empty: str = "zero",
    per_path: bool = False,
) -> VideoAgreement:
    la, lb, size_wh, hz, notes = load_pair(pair, size, horizon)
    # A width of None: the thesis's 300 px at 1280 wide, scaled to this video.
    default = PathShape.for_size(size_wh).max_width
    widths = [default if w is None else w for w in widths]
    frames = _frames(la, lb)
    data = [
        (
            [p.xy for p in la.frames[f].paths] if f in la else [],
            [p.xy for p in lb.frames[f].paths] if f in lb else [],
        )
        for f in frames
    ]
    areas = frame_areas(data, widths, size_wh, hz)
    matches = None
    if per_path:
        matches = [
            [
                (f, m)
                for f, (a, b) in zip(frames, data, strict=True)
                for m in match_paths(a, b, PathShape(size_wh, hz, w))
            ]
            for w in widths
        ]
    return VideoAgreement(
        pair.key,
        size_wh,
        hz,
        np.array(frames, int),
        areas.area_a,
        areas.area_b,
        areas.inter,
        areas.iou(empty),
        notes,
        matches,
    )


def agree_all(
    pairs: list[Pair],
    widths: Sequence[float],
    size=None,
    horizon=None,
    empty: str = "zero",
    progress: Callable[[int, int], None] | None = None,
    per_path: bool = False,
) -> list[VideoAgreement]:
    out = []
    for i, p in enumerate(pairs):
        out.append(agree_pair(p, widths, size, horizon, empty, per_path))
        if progress is not None:
            progress(i + 1, len(pairs))
    return out


def total_iou(results: list[VideoAgreement]) -> np.ndarray:
    """Mean IoU over all frames of all videos, per width (skipped frames left out)."""
    if not results:
        return np.array([])
    allf = np.concatenate([r.iou for r in results], axis=0)
    with np.errstate(invalid="ignore"):
        return np.nanmean(allf, axis=0) if len(allf) else np.full(allf.shape[1], np.nan)


def total_path_iou(results: list[VideoAgreement]) -> np.ndarray:
    """Mean IoU over the paired paths of all frames of all videos, per width."""
    if not results:
        return np.array([])
    n = len(results[0].per_path or [])
    return np.array(
        [path_summary([m for r in results for _, m in (r.per_path or [])[w]])[0] for w in range(n)]
    )


def per_path_csv(results: list[VideoAgreement], width_idx: int = 0) -> str:
    """One row per frame and path: ``video,frame,path_a,path_b,iou`` (a path index empty
    where that annotator's path was paired with none of the other's)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["video", "frame", "path_a", "path_b", "iou"])
    for r in results:
        for f, m in (r.per_path or [[]])[width_idx]:
            w.writerow(
                [
                    r.key,
                    int(f),
                    "" if m.a is None else m.a,
                    "" if m.b is None else m.b,
                    f"{m.iou:.6f}",
                ]
            )
    return out.getvalue()


def per_frame_csv(results: list[VideoAgreement], width_idx: int = 0) -> str:
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["video", "frame", "iou", "area_a", "area_b", "intersection", "union"])
    for r in results:
        for k, f in enumerate(r.frames):
            iou = r.iou[k, width_idx]
            a, b, i = r.area_a[k, width_idx], r.area_b[k, width_idx], r.inter[k, width_idx]
            w.writerow(
                [
                    r.key,
                    int(f),
                    "" if np.isnan(iou) else f"{iou:.6f}",
                    f"{a:.3f}",
                    f"{b:.3f}",
                    f"{i:.3f}",
                    f"{a + b - i:.3f}",
                ]
            )
    return out.getvalue()


@dataclass(frozen=True)
class WorstFrame:
    video: str
    frame: int
    iou: float
    area_a: float
    area_b: float


def worst_frames(results: list[VideoAgreement], n: int, width_idx: int = 0) -> list[WorstFrame]:
    """The ``n`` frames of lowest IoU over all videos (worst first; ties by video and
    frame); frames skipped (``--empty skip``) are not among them."""
    rows = [
        WorstFrame(
            r.key,
            int(f),
            float(r.iou[k, width_idx]),
            float(r.area_a[k, width_idx]),
            float(r.area_b[k, width_idx]),
        )
        for r in results
        for k, f in enumerate(r.frames)
        if not np.isnan(r.iou[k, width_idx])
    ]
    rows.sort(key=lambda w: (w.iou, w.video, w.frame))
    return rows[:n]


def worst_table(rows: list[WorstFrame]) -> str:
    """The worst frames as aligned text: video, frame, IoU, A's and B's areas (px²)."""
    name_w = max([len("video")] + [len(r.video) for r in rows])
    lines = [f"{'video':<{name_w}}  {'frame':>7}  {'iou':>6}  {'area_a':>10}  {'area_b':>10}"]
    for r in rows:
        lines.append(
            f"{r.video:<{name_w}}  {r.frame:>7}  {r.iou:>6.4f}  {r.area_a:>10.0f}  "
            f"{r.area_b:>10.0f}"
        )
    return "\n".join(lines)


# --------------------------------------------------------------------------- widths & knee


#: At most this many widths in one sweep (each is a pass over every frame).
MAX_WIDTHS = 1000
#: The largest width we take, in source pixels.
MAX_WIDTH = 100_000.0


def parse_widths(text: str) -> np.ndarray:
    """``100:600:25`` (inclusive) or ``100,200,300``: finite positive widths, at most
    :data:`MAX_WIDTHS` of them."""
    where = f"--widths {show(text)}"
    try:
        if ":" in text:
            if text.count(":") != 2:
                raise BadValue(f"{text.count(':') + 1} parts")
            lo, hi, step = (
                number(v, "width", lo=0, hi=MAX_WIDTH, lo_open=True) for v in text.split(":")
            )
            if hi < lo:
                raise TuilabelError(f"{where}: HI {hi:g} is below LO {lo:g}")
            count = math.floor((hi - lo) / step + 0.5) + 1
            if count > MAX_WIDTHS:
                raise TuilabelError(
                    f"{where}: {count} widths; at most {MAX_WIDTHS} (use a larger STEP)"
                )
            return lo + step * np.arange(count)
        vals = [number(v, "width", lo=0, hi=MAX_WIDTH, lo_open=True) for v in text.split(",")]
    except BadValue as e:
        raise TuilabelError(
            f"{where}: {e}; expected LO:HI:STEP (e.g. 100:600:25) or a comma-separated list "
            "of positive widths"
        ) from None
    if len(vals) > MAX_WIDTHS:
        raise TuilabelError(f"{where}: {len(vals)} widths; at most {MAX_WIDTHS}")
    return np.array(vals, float)


def read_table(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A two-column (width, iou) CSV, header optional: finite positive widths, IoU in 0..1."""
    text = read_text_file(Path(path), "table")
    xs, ys = [], []
    for line, row in csv_rows(text, str(path), TuilabelError):
        row = [c.strip() for c in row if c.strip()]
        if not row:
            continue
        if len(row) < 2:
            raise TuilabelError(
                f"{path}:{line}: expected two numbers (width, iou), got {show(','.join(row))}"
            )
        try:
            x = number(row[0], "width", lo=0, hi=MAX_WIDTH, lo_open=True)
            y = number(row[1], "IoU", lo=0, hi=1)
        except BadValue as e:
            if line == 1 and not _numeric(row[0]):
                continue  # a header
            raise TuilabelError(f"{path}:{line}: {e}") from None
        xs.append(x)
        ys.append(y)
        if len(xs) > MAX_WIDTHS:
            raise TuilabelError(f"{path}: more than {MAX_WIDTHS} rows")
    if len(xs) < 3:
        raise TuilabelError(f"{path}: a knee needs at least 3 rows, found {len(xs)}")
    order = np.argsort(xs)
    return np.array(xs)[order], np.array(ys)[order]


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def find_knee(widths: np.ndarray, ious: np.ndarray) -> tuple[float, float] | None:
    """The knee of an increasing, concave curve (kneed, as the thesis did)."""
    from kneed import KneeLocator

    if np.ptp(np.asarray(ious, float)) == 0:
        return None  # a flat curve has no knee (kneed would divide by its zero range)
    k = KneeLocator(list(widths), list(ious), curve="concave", direction="increasing")
    if k.knee is None:
        return None
    return float(k.knee), float(ious[list(widths).index(k.knee)])


def table_csv(widths: np.ndarray, ious: np.ndarray, path_ious: np.ndarray | None = None) -> str:
    """``width,iou`` rows; with ``path_ious`` a third column, ``path_iou`` (the mean IoU of
    the paired paths)."""
    if path_ious is None:
        rows = (f"{w:g},{i:.4f}\n" for w, i in zip(widths, ious, strict=True))
        return "width,iou\n" + "".join(rows)
    rows = (f"{w:g},{i:.4f},{p:.4f}\n" for w, i, p in zip(widths, ious, path_ious, strict=True))
    return "width,iou,path_iou\n" + "".join(rows)


def ascii_curve(
    xs: np.ndarray,
    ys: np.ndarray,
    knee: tuple[float, float] | None,
    width: int = 60,
    height: int = 12,
) -> str:
    """The curve drawn with characters, for the terminal."""
    grid = [[" "] * width for _ in range(height)]
    x0, x1 = float(xs.min()), float(xs.max())
    y0, y1 = float(np.nanmin(ys)), float(np.nanmax(ys))
    span_x, span_y = (x1 - x0) or 1, (y1 - y0) or 1
    for x, y in zip(xs, ys, strict=True):
        c = int(round((x - x0) / span_x * (width - 1)))
        r = height - 1 - int(round((y - y0) / span_y * (height - 1)))
        grid[r][c] = "*"
    if knee is not None:
        c = int(round((knee[0] - x0) / span_x * (width - 1)))
        for r in range(height):
            if grid[r][c] == " ":
                grid[r][c] = "|"
        r = height - 1 - int(round((knee[1] - y0) / span_y * (height - 1)))
        grid[r][c] = "K"
    lines = [f"{y1:6.3f} +" + "".join(grid[0])]
    lines += ["       |" + "".join(row) for row in grid[1:-1]]
    lines += [f"{y0:6.3f} +" + "".join(grid[-1])]
    lines += ["        " + f"{x0:<10g}" + " " * (width - 20) + f"{x1:>10g}"]
    return "\n".join(lines)


def plot_png(path: Path, xs, ys, knee, title="IoU against max width") -> None:
    fig, ax = new_axes()
    ax.plot(xs, ys, "o-", color="#1f77b4")
    if knee is not None:
        ax.axvline(knee[0], color="#d62728", ls="--", lw=1)
        ax.plot(
            [knee[0]],
            [knee[1]],
            "o",
            color="#d62728",
            label=f"knee: {knee[0]:g} px, IoU {knee[1]:.4f}",
        )
        ax.legend(loc="lower right")
    ax.set_xlabel("max width (px)")
    ax.set_ylabel("IoU")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    save_figure(fig, path)
