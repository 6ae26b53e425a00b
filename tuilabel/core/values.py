"""One checker for every number a user hands us: flags, config settings and file fields.

A value is parsed, checked finite and checked in range in one call, and a bad one raises
:class:`BadValue` whose message names the value and what was expected (the caller prefixes
where it came from: ``--width``, ``config.toml: [settings] track_frames``, ``a.csv:7: x``).
"""

from __future__ import annotations

import math
from typing import Any

from .errors import TuilabelError

#: Text longer than this is cut when echoed in a message.
SHOW_CHARS = 60


class BadValue(TuilabelError):
    """A number that is not a number, not finite, or out of range."""


def show(value: object, limit: int = SHOW_CHARS) -> str:
    """``value`` as one short, printable line for a message: control characters escaped,
    long text cut in the middle."""
    raw = value if isinstance(value, str) else str(value)
    text = raw.encode("unicode_escape", "backslashreplace").decode("ascii").replace("'", "\\'")
    if len(text) > limit:
        half = (limit - 1) // 2
        return f"'{text[:half]}…{text[-half:]}' ({len(raw)} characters)"
    return f"'{text}'" if isinstance(value, str) else text


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else f"{v:g}"


def _range_text(lo: float | None, hi: float | None, lo_open: bool, integer: bool) -> str:
    kind = "a whole number" if integer else "a number"
    if lo is None and hi is None:
        return kind
    if hi is None:
        return f"{kind} {'>' if lo_open else '>='} {_num(lo)}"
    if lo is None:
        return f"{kind} <= {_num(hi)}"
    return f"{kind} in {'(' if lo_open else '['}{_num(lo)}, {_num(hi)}]"


def number(
    value: Any,
    what: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    integer: bool = False,
) -> float | int:
    """``value`` (text or a number) as a finite float (or int with ``integer``) within
    ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); :class:`BadValue` otherwise."""
    expected = _range_text(lo, hi, lo_open, integer)
    if isinstance(value, bool):
        raise BadValue(f"{what} {value!r}: expected {expected}")
    if isinstance(value, str):
        text = value.strip()
        try:
            v: float | int = int(text) if integer else float(text)
        except ValueError:
            raise BadValue(f"{what} {show(value)}: expected {expected}") from None
    elif isinstance(value, int):
        v = value if integer else float(value)
    elif isinstance(value, float) and not integer:
        v = value
    else:
        raise BadValue(f"{what} {show(value)}: expected {expected}")
    if not math.isfinite(v):
        raise BadValue(f"{what} {show(value)} is not finite: expected {expected}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise BadValue(f"{what} {show(value)}: expected {expected}")
    if hi is not None and v > hi:
        raise BadValue(f"{what} {show(value)}: expected {expected}")
    return v
