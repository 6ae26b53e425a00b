"""A person's time, estimated by the Keystroke-Level Model from what the annotator did.

The Keystroke-Level Model (Card, Moran & Newell, *The Psychology of Human-Computer
Interaction*, 1983, ch. 8; the operators as in Card, Moran & Newell, "The keystroke-level
model for user performance time with interactive systems", CACM 23(7), 1980, Fig. 1) adds
up a few operator times:

* ``K`` a keystroke: 0.28 s for an average non-secretary typist (40 wpm), 0.20 s for an
  average skilled typist (55 wpm);
* ``M`` mentally preparing an action: 1.35 s;
* ``P`` pointing with a mouse at a target: 1.1 s (a click adds a ``K``, as the issue that
  asked for this model counts it).

To them the labeler adds the time spent *watching* frames play (``r``, ``p``, the review
after ``t``): the frames played divided by the video's frame rate and the playback speed.
How late ``p`` stops a review after the frame that needs mending is a reaction time, from
the same book's Model Human Processor (ch. 2): a simple reaction is a perceptual, a
cognitive and a motor cycle, 100 + 70 + 70 = 240 ms (range 105-470 ms). It sets how far the
review runs on and how many frames the person steps back, not a cost of its own.

Where the M's go (the model's heuristics put one before each unit of decision): one per
keyframe (this frame needs mending), and one per *positioning gesture*: a point the person
places or moves to a spot of their choosing, or a line (or its part beyond a grabbed point)
shifted across as a whole. Keys that carry no decision of their own (``t``, ``r``, frame
steps, the cursor keys of a gesture) cost only their ``K``.
"""

from __future__ import annotations

from dataclasses import dataclass

#: K, average non-secretary typist (CMN 1980, Fig. 1: 0.28 s, 40 wpm).
K_AVERAGE = 0.28
#: K, average skilled typist (CMN 1980, Fig. 1: 0.20 s, 55 wpm).
K_SKILLED = 0.20
#: M, mental preparation (CMN 1980, Fig. 1).
M_MENTAL = 1.35
#: P, pointing at a target on a display with a mouse (CMN 1980, Fig. 1).
P_POINT = 1.1
#: A simple reaction to a seen event, the Model Human Processor's cycles tau_P + tau_C +
#: tau_M = 100 + 70 + 70 ms (CMN 1983, ch. 2; range 105-470 ms): how late 'p' stops a review
#: after the frame that needs mending (a judgement of a line's drift is no simpler).
R_REACTION = 0.24
#: The thesis's annotators: 0.31 and 0.40 s a frame (its Table 3.2); the faster one is
#: the yardstick.
THESIS_SECONDS_PER_FRAME = 0.31


@dataclass(frozen=True)
class Operators:
    """The operator times (seconds)."""

    keystroke: float = K_AVERAGE
    mental: float = M_MENTAL
    point: float = P_POINT


#: The operators as the issue asks them measured (K = 0.28).
AVERAGE = Operators()


@dataclass(frozen=True)
class TimeEstimate:
    """A person's estimated time over ``frames`` frames, by operator (seconds)."""

    frames: int
    keys_s: float
    mental_s: float
    pointing_s: float
    watching_s: float

    @property
    def total_s(self) -> float:
        return self.keys_s + self.mental_s + self.pointing_s + self.watching_s

    @property
    def per_frame(self) -> float:
        return self.total_s / max(1, self.frames)

    @property
    def thesis_ratio(self) -> float:
        """How many times faster than the thesis's faster annotator (0.31 s a frame)."""
        return THESIS_SECONDS_PER_FRAME / self.per_frame if self.per_frame > 0 else float("inf")


def estimate(
    frames: int,
    keystrokes: int,
    decisions: int,
    pointing: int,
    watched_s: float,
    ops: Operators = AVERAGE,
) -> TimeEstimate:
    """The time of ``keystrokes`` K's, ``decisions`` M's, ``pointing`` P's and
    ``watched_s`` seconds of playback, over ``frames`` frames. A mouse click is counted by
    the caller as a keystroke as well as a pointing gesture."""
    if min(frames, keystrokes, decisions, pointing) < 0 or watched_s < 0:
        raise ValueError("counts and seconds must not be negative")
    return TimeEstimate(
        frames,
        keys_s=keystrokes * ops.keystroke,
        mental_s=decisions * ops.mental,
        pointing_s=pointing * ops.point,
        watching_s=watched_s,
    )
