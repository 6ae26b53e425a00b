"""Terminal replies that reach the labeler as keys, told apart from keys a person pressed.

The labeler asks the terminal things (device attributes, graphics support, the cursor
position). A reply that comes late (a slow link, past the probe's deadline) or twice, and
that Textual's parser does not know, is handed on as one key per character: the escape is
dropped (or shown as ``^``), and ``ESC [ ? 6 3 ; … c`` arrives as ``[`` (narrower path),
``?`` (help), digits, ``;`` and ``c`` (copy the previous frame): edits nobody made. The
characters of one reply come in one burst, in a shape no person types in one: this module
recognises those shapes; :class:`ReplyFilter` holds a key that could begin one until the
next key (or a short wait) says whether it did.

Shapes (after an optional ``^``, the escape as Textual reissues it):

* CSI replies: ``[`` then at least one parameter character (digits ``; : ? < = > $`` and
  space) then a final character ``@``..``~``: DA1 ``[?63;…c``, DSR ``[0n`` and ``[12;40R``,
  DECRPM ``[?2026;2$y``, XTSMGRAPHICS ``[?1;0;256S``, window reports ``[4;700;1400t``;
* kitty graphics replies: ``_G…`` up to the string terminator ``\\`` (``^\\``);
* DCS replies (DECRQSS, XTGETTCAP, XTVERSION): ``P`` then ``0-9 > + | ! = $`` … ``\\``;
* OSC replies (colour queries): ``]`` digits ``;`` … up to ``\\`` or BEL.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from enum import Enum

#: Complete replies, as the characters of the keys they arrive as.
_REPLY = re.compile(
    r"\^?(?:"
    r"\[[0-9;:?<=>$ ]+[@-~]"  # CSI
    r"|_G[^\\]*\^?\\"  # kitty graphics (APC)
    r"|P[0-9>+|!=$][^\\]*\^?\\"  # DCS
    r"|\][0-9]+;[^\\\x07]*(?:\^?\\|\x07)"  # OSC
    r")",
    re.S,
)
#: Every beginning of one (each group optional, so any prefix matches in full).
_PREFIX = re.compile(
    r"\^?(?:"
    r"\[[0-9;:?<=>$ ]*"
    r"|_(?:G[^\\]*\^?)?"
    r"|P(?:[0-9>+|!=$][^\\]*\^?)?"
    r"|\](?:[0-9]+(?:;[^\\\x07]*\^?)?)?"
    r")?",
    re.S,
)


#: The characters a reply's keys can begin with (the escape shown as "^", or dropped).
STARTS = frozenset("^[_P]")


class Verdict(Enum):
    REPLY = "reply"  # a whole terminal reply: drop its keys
    MAYBE = "maybe"  # the beginning of one: wait for the next key
    KEYS = "keys"  # keys a person pressed


def classify(chars: str) -> Verdict:
    """What the characters of a run of keys are (see the module's shapes)."""
    if _REPLY.fullmatch(chars):
        return Verdict.REPLY
    if chars and _PREFIX.fullmatch(chars):
        return Verdict.MAYBE
    return Verdict.KEYS


class ReplyFilter:
    """Holds keys while they may be a terminal reply; hands on the ones that are not.

    :meth:`offer` takes each key as it comes (its character, or None for a key with none)
    and returns the keys to act on now, in order: none while a reply may be under way,
    none for a whole reply (its keys are dropped), else the held keys and this one.
    :meth:`flush` (after a short wait with no key) hands on what is held.
    """

    def __init__(self, on_reply: Callable[[str], None] | None = None) -> None:
        self.held: list[tuple[str, object]] = []
        self.on_reply = on_reply
        self.replies = 0  # replies dropped so far
        self.offered = 0  # keys offered so far

    def passes(self, char: str | None) -> bool:
        """Can this key go on at once, untouched (nothing held, and no reply begins with
        it)? Most keys can."""
        return not self.held and char not in STARTS

    def offer(self, char: str | None, key: object) -> list[object]:
        self.offered += 1
        chars = "".join(c for c, _ in self.held) + (char or "")
        if char is None or len(char) != 1:
            out = [k for _, k in self.held] + [key]
            self.held = []
            return out
        verdict = classify(chars)
        if verdict is Verdict.REPLY:
            self.held = []
            self.replies += 1
            if self.on_reply is not None:
                self.on_reply(chars)
            return []
        if verdict is Verdict.MAYBE:
            self.held.append((char, key))
            return []
        if self.held:
            # Not a reply after all: the held keys are keys, and this one begins anew.
            out = [k for _, k in self.held]
            self.held = []
            return out + self.offer(char, key)
        return [key]

    def wait(self, short: float, escape_delay: float) -> float:
        """How long to hold the keys held for the rest of a reply: a CSI reply has no
        escape inside and comes in one burst (``short``); the others end in ``ESC \\``,
        which Textual's parser hands on only after its ``escape_delay``."""
        chars = "".join(c for c, _ in self.held).lstrip("^")
        return short if chars.startswith("[") else escape_delay + short

    def flush(self) -> list[object]:
        out = [k for _, k in self.held]
        self.held = []
        return out
