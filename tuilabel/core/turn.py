"""Label files turned by quarter turns: for those written on a rotated video's frames as
they are stored (sideways), before the labeler showed such videos upright.

A phone stores its video in the sensor's orientation and a display matrix that turns it
upright (a quarter turn held upright, a half turn held the other way round). Every reader
of ours turns the frames upright (:mod:`.avframes`, as OpenCV does), so label coordinates
are upright ones. A labeler that showed the stored frames wrote the stored frames'
coordinates: such a file is refused (a point outside the upright frame) or, where every
point fits both, lies on the frame sideways or upside down. :func:`turn_labels` turns it
as the frames are turned; :func:`looks_stored` tells such a file by its lines, which run
from where the stored frame's bottom is, not up from the bottom of the frame shown.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import TuilabelError
from .labels import FrameLabel, Labels, PathLabel, read_labels

#: Of a file's lines (a frame's path of two points or more), the share that rise (see
#: :func:`upright_share`) that makes it look upright, and the share under which it looks
#: turned where, turned as the video's frames are, it is upright.
UPRIGHT_SHARE = 0.8
TURNED_SHARE = 0.5
SAMPLE_FRAMES = 2000  # the frames a long file is judged on (evenly spread)


def turn_xy(xy: np.ndarray, turns: int, stored_wh: tuple[int, int]) -> np.ndarray:
    """Points of a frame stored ``stored_wh`` (width, height) where they lie once the
    frame is turned ``turns`` quarter turns counter-clockwise, as ``np.rot90`` turns its
    pixels (pixel (x, y) of the stored frame is pixel (x', y') of the turned one)."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    x, y = xy[:, 0], xy[:, 1]
    w, h = stored_wh
    k = turns % 4
    if k == 0:
        return xy.copy()
    if k == 1:
        return np.column_stack([y, (w - 1) - x])
    if k == 2:
        return np.column_stack([(w - 1) - x, (h - 1) - y])
    return np.column_stack([(h - 1) - y, x])


def turned_size(stored_wh: tuple[int, int], turns: int) -> tuple[int, int]:
    w, h = stored_wh
    return (h, w) if turns % 2 else (w, h)


def turn_labels(labels: Labels, turns: int, stored_wh: tuple[int, int]) -> Labels:
    """``labels`` with every point turned as :func:`turn_xy` says; ids, sources, widths,
    decisions and a file's own columns kept."""
    frames = {
        f: FrameLabel(
            tuple(
                PathLabel(
                    tuple(map(tuple, turn_xy(p.xy, turns, stored_wh).tolist())) if len(p) else (),
                    p.ids,
                    p.source,
                    p.width,
                )
                for p in label.paths
            )
        )
        for f, label in labels.frames.items()
    }
    return Labels(
        frames, dict(labels.decided), labels.with_decided, labels.extra_columns, dict(labels.extra)
    )


def _sample(labels: Labels) -> Labels:
    """Up to :data:`SAMPLE_FRAMES` of the frames of ``labels``, evenly spread."""
    frames = sorted(labels.frames)
    if len(frames) <= SAMPLE_FRAMES:
        return labels
    picked = np.linspace(0, len(frames) - 1, SAMPLE_FRAMES).astype(int)
    return Labels({frames[i]: labels.frames[frames[i]] for i in picked})


def upright_share(labels: Labels) -> float | None:
    """Of the lines of ``labels`` (up to :data:`SAMPLE_FRAMES` frames, evenly spread), the
    share that rise from their first point (nearest the camera, at the bottom of the
    frame) to their last more than they go sideways; None where no frame has a line of
    two points. A file of a quarter-turned video's stored frames has its lines run
    sideways, one of a half-turned one downwards."""
    lines = upright = 0
    for label in _sample(labels).frames.values():
        for p in label.paths:
            if len(p) < 2:
                continue
            (x0, y0), (x1, y1) = p.xy[0], p.xy[-1]
            lines += 1
            upright += bool(y0 - y1 > abs(x1 - x0))
    return upright / lines if lines else None


def looks_stored(labels: Labels, turns: int, stored_wh: tuple[int, int]) -> bool:
    """Whether ``labels`` look written on the stored frames of a video turned ``turns``
    quarter turns to show it: its lines do not start at the bottom (under
    :data:`TURNED_SHARE` of them), and turned as the frames are they do (at least
    :data:`UPRIGHT_SHARE`)."""
    if turns % 4 == 0:
        return False
    sample = _sample(labels)  # (an hour's file: the sample turned, not its every frame)
    now = upright_share(sample)
    if now is None or now >= TURNED_SHARE:
        return False
    then = upright_share(turn_labels(sample, turns, stored_wh))
    return then is not None and then >= UPRIGHT_SHARE


def turn_command(label_file: Path, video: Path) -> str:
    """The command that writes ``label_file`` turned upright (what the messages advise)."""
    return f"tuilabel turn {label_file} --video {video} -o NEW"


def stored_coordinates(label_file: Path, video: Path, turns: int, stored_wh, shown_wh) -> str:
    """Of a label file the reader refused at the size a rotated video is shown: why, where
    it reads at the size its frames are stored (a file written on the stored frames), else
    "". (Not for a video shown as stored.)"""
    if turns % 4 == 0 or turned_size(stored_wh, turns) != tuple(shown_wh):
        return ""
    try:
        read_labels(label_file, tuple(stored_wh))
    except (TuilabelError, OSError):
        return ""
    return (
        f"its points fit this video's frames as they are stored ({stored_wh[0]}x"
        f"{stored_wh[1]}, shown turned to {shown_wh[0]}x{shown_wh[1]}): written by a labeler "
        f"that showed the video as stored? `{turn_command(label_file, video)}` writes it "
        "turned upright"
    )


def lines_as_stored(labels: Labels, label_file: Path, video: Path, turns: int, stored_wh) -> str:
    """Of a label file that reads on a rotated video: why it looks written on the video's
    stored frames (:func:`looks_stored`), else ""."""
    if not looks_stored(labels, turns, stored_wh):
        return ""
    return (
        f"{label_file.name}: its lines start where this video's stored frames have their "
        f"bottom (it is shown turned {turns % 4} quarter turn(s)), not at the bottom of the "
        f"frame shown: written by a labeler that showed the video as stored? "
        f"`{turn_command(label_file, video)}` writes it turned upright"
    )
