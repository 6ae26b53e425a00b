"""A simulated adjudicator: two annotators' labels made into one, as a person would with
``tuilabel adjudicate``, and what it cost them.

It drives the adjudicator's own session (:class:`~tuilabel.tui.adjudication.
AdjudicationSession`, the logic under the keys) on a consensus file in a temporary folder:
from the worst frame on it presses ``n`` to the next undecided frame, looks (one ``M``) and
takes (``1``, ``2`` or ``3``) whichever of A's paths, B's and their mean lies closest to what
it sees (the true path: the IoU of its polygon with the truth's); given a person's habits, it
mends a choice that still needs it, as the simulated annotator mends a keyframe. Frames that
stay below ``edit_below`` IoU with the truth are counted. Its time is the Keystroke-Level Model's
(:mod:`.timemodel`), as the simulated annotator's.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..core.frames import FrameSource
from ..core.geometry import PathShape, frame_polygon
from ..core.labels import FrameLabel, Labels
from ..core.store import LabelStore
from .annotator import Effort, Habits, SimulatedAnnotator, _true_line

KEY_OF = {"a": "1", "b": "2", "mean": "3"}


@dataclass
class Adjudication:
    """What the simulated adjudicator made and did."""

    labels: Labels  # the consensus
    effort: Effort  # keys ('n' and the choices), decisions (one M a frame looked at)
    decided: dict[str, int]  # how many frames each way (a, b, mean, auto)
    to_edit: int  # frames whose best choice stays below ``edit_below`` IoU with the truth


def frame_iou(label: FrameLabel | None, truth: FrameLabel, shape: PathShape, dense=None) -> float:
    """The IoU of a frame's polygons with the truth's (its dense line where given)."""
    if label is None or not label.drawn:
        return 0.0
    lines = [_true_line(dense, truth, p) for p in range(len(truth.paths)) if len(truth.paths[p])]
    tpoly = frame_polygon(lines, shape)
    lpoly = frame_polygon([q.xy for q in label.drawn.values()], shape)
    union = tpoly.union(lpoly).area
    return tpoly.intersection(lpoly).area / union if union > 0 else 0.0


def adjudicate(
    source: FrameSource,
    a: Labels,
    b: Labels,
    truth: Labels,
    below: float = 0.9,
    dense: dict | None = None,
    edit_below: float = 0.8,
    habits: Habits | None = None,
) -> Adjudication:
    """Decide every frame A and B agree on less than ``below`` (worst first), by the truth;
    with ``habits`` (a careful person's: the simulated annotator's), a choice that still
    needs mending by their rules (drifted past their tolerance, too few points, short of the
    trail's ends) is then mended as they would mend a keyframe, keys counted, and decided
    ``edited``."""
    from ..tui.adjudication import AdjudicationSession
    from ..tui.session import Settings

    effort = Effort(frames=source.info.frame_count)
    dense = dense or {}
    with tempfile.TemporaryDirectory() as tmp:
        store = LabelStore(Path(tmp) / "consensus.labels.csv", source.info.size_wh, lock=True)
        try:
            s = AdjudicationSession(
                source, store, "simulated.adjudication", "walk", Path(tmp) / "schema.csv",
                Settings(blend=False), a=a, b=b, below=below,
            )  # fmt: skip
            shape = s.shape
            mender = SimulatedAnnotator(habits, None, dense) if habits is not None else None
            to_edit = 0
            first = True
            while s.pending():
                if not first:
                    effort.press("n")
                    f = s.next_worst(1)
                    assert f is not None
                    s.goto(f)
                first = False
                f = s.frame
                t = truth.get(f)
                effort.decisions += 1
                options = {
                    "a": a.get(f),
                    "b": b.get(f),
                    "mean": s.labels.get(f),  # the undecided frame holds the mean
                }
                if t is None:  # no truth here: the mean, as the tool would leave it
                    best = "mean"
                    score = 1.0
                else:
                    scores = {k: frame_iou(v, t, shape, dense.get(f)) for k, v in options.items()}
                    best = max(scores, key=lambda k: (scores[k], k == "mean"))
                    score = scores[best]
                if options[best] is None or not options[best].drawn:
                    best = "mean"
                effort.press(KEY_OF[best])
                assert s.take(best), s.last_message
                if mender is not None and t is not None and mender._needs_fix(s.current(), t, f):
                    mender.cursor = s.cursor.copy()
                    work = s.labels.copy()
                    mender._new_keyframe(work, f, truth, s.info.size_wh, effort, s.current())
                    s.edit_frame(work[f])
                    s.cursor = mender.cursor.copy()
                    score = frame_iou(s.current(), t, shape, dense.get(f))
                if score < edit_below:
                    to_edit += 1
            labels = s.labels.copy()
        finally:
            store.close()
    counts: dict[str, int] = {}
    for how in labels.decided.values():
        counts[how] = counts.get(how, 0) + 1
    return Adjudication(labels, effort, counts, to_edit)
