"""What the terminal can draw, asked before the app starts.

Queries, in this order: the kitty graphics query (a 1x1 image, ``a=q``), XTSMGRAPHICS for the
number of sixel colour registers and the largest sixel image, the cell size in pixels
(``CSI 16 t``) and the window size in pixels (``CSI 14 t``), and last primary device attributes
(DA1, ``CSI c``). Every terminal answers DA1 and answers in order, so DA1's reply is the
sentinel: when it has come, every other answer that will ever come has come. A deadline (1.5 s
by default, ``TUILABEL_PROBE_TIMEOUT``) holds over a slow SSH link; when it passes, nothing
is assumed and half blocks are drawn. The cell size in pixels comes first from ``TIOCGWINSZ``
(OpenSSH forwards it), then from the terminal's answers.

Pure parsing (:func:`parse`) and choosing (:func:`choose`) are apart from the terminal I/O
(:func:`probe_tty`), so that recorded replies can be tested.
"""

from __future__ import annotations

import os
import re
import select
import time
from dataclasses import dataclass, field

from ..core.errors import TuilabelError

KITTY_ID = 31
QUERIES = (
    f"\x1b_Gi={KITTY_ID},s=1,v=1,a=q,t=d,f=24;AAAA\x1b\\"
    "\x1b[?1;1;0S"  # XTSMGRAPHICS: colour registers
    "\x1b[?2;1;0S"  # XTSMGRAPHICS: sixel geometry
    "\x1b[16t"  # cell size in pixels
    "\x1b[14t"  # text area in pixels
    "\x1b[c"  # DA1: the sentinel
).encode()
DEFAULT_TIMEOUT = 1.5

_DA1 = re.compile(rb"\x1b\[\?([0-9;]*)c")
_XTSM = re.compile(rb"\x1b\[\?([12]);([0-9]+);([0-9;]*)S")
_KITTY = re.compile(rb"\x1b_Gi=" + str(KITTY_ID).encode() + rb";([^\x1b]*)\x1b\\")
_CELL = re.compile(rb"\x1b\[6;([0-9]+);([0-9]+)t")
_AREA = re.compile(rb"\x1b\[4;([0-9]+);([0-9]+)t")


@dataclass
class Caps:
    """What the terminal said (or did not)."""

    answered: bool = False  # DA1 came before the deadline
    sixel: bool = False  # DA1 lists 4 (sixel graphics)
    colour_registers: int = 0
    sixel_max_wh: tuple[int, int] | None = None
    kitty: bool = False
    cell_wh: tuple[int, int] | None = None  # pixels per cell
    area_wh: tuple[int, int] | None = None  # text area in pixels
    seconds: float = 0.0
    attributes: tuple[int, ...] = field(default_factory=tuple)
    raw: bytes = b""  # what came back, as it came


def parse(data: bytes) -> Caps:
    """Read the terminal's answers to :data:`QUERIES` (any order, any noise between)."""
    caps = Caps(raw=data)
    m = _DA1.search(data)
    if m:
        caps.answered = True
        caps.attributes = tuple(int(a) for a in m.group(1).split(b";") if a)
        caps.sixel = 4 in caps.attributes
    for item, status, value in _XTSM.findall(data):
        if status != b"0":
            continue
        vals = [int(v) for v in value.split(b";") if v]
        if item == b"1" and vals:
            caps.colour_registers = vals[0]
        elif item == b"2" and len(vals) >= 2:
            caps.sixel_max_wh = (vals[0], vals[1])
    m = _KITTY.search(data)
    caps.kitty = bool(m and m.group(1) == b"OK")
    m = _CELL.search(data)
    if m and int(m.group(1)) > 0 and int(m.group(2)) > 0:
        caps.cell_wh = (int(m.group(2)), int(m.group(1)))
    m = _AREA.search(data)
    if m and int(m.group(1)) > 0 and int(m.group(2)) > 0:
        caps.area_wh = (int(m.group(2)), int(m.group(1)))
    return caps


def window_pixels(fd: int) -> tuple[int, int, int, int] | None:
    """(cols, rows, width px, height px) of the terminal on ``fd``, from TIOCGWINSZ."""
    import fcntl
    import struct
    import termios

    try:
        rows, cols, xpix, ypix = struct.unpack(
            "HHHH", fcntl.ioctl(fd, termios.TIOCGWINSZ, b"\0" * 8)
        )
    except OSError:
        return None
    return cols, rows, xpix, ypix


def cell_pixels(caps: Caps, winsize: tuple[int, int, int, int] | None) -> tuple[int, int] | None:
    """Pixels per cell: TIOCGWINSZ first, then the terminal's own answers."""
    if winsize:
        cols, rows, xpix, ypix = winsize
        if cols and rows and xpix and ypix:
            return xpix // cols, ypix // rows
    if caps.cell_wh:
        return caps.cell_wh
    if caps.area_wh and winsize and winsize[0] and winsize[1]:
        return caps.area_wh[0] // winsize[0], caps.area_wh[1] // winsize[1]
    return None


@dataclass(frozen=True)
class Choice:
    """The renderer to use and why, for the status line."""

    renderer: str  # "halfblock", "sixel" or "kitty"
    reason: str
    cell_wh: tuple[int, int] | None = None
    colour_registers: int = 0
    max_wh: tuple[int, int] | None = None  # the largest sixel image the terminal draws

    @property
    def label(self) -> str:
        names = {"halfblock": "half blocks", "sixel": "sixel", "kitty": "kitty"}
        return names[self.renderer] + (f" ({self.reason})" if self.reason else "")


def in_multiplexer(env: dict[str, str]) -> str | None:
    """'tmux' or 'screen' when running inside one (they swallow or misplace images)."""
    if env.get("TMUX"):
        return "tmux"
    term = env.get("TERM", "")
    if term.startswith("tmux"):
        return "tmux"
    if term.startswith("screen") or env.get("STY"):
        return "screen"
    return None


def choose(
    wanted: str,
    caps: Caps | None,
    env: dict[str, str],
    winsize: tuple[int, int, int, int] | None = None,
) -> Choice:
    """The renderer for ``--render wanted`` given the answers (``caps`` None: not probed)."""
    if wanted == "halfblock":
        return Choice("halfblock", "")
    mux = in_multiplexer(env)
    if mux:
        return Choice("halfblock", f"inside {mux}")
    if caps is None or not caps.answered:
        return Choice("halfblock", "the terminal did not answer")
    cell = cell_pixels(caps, winsize)
    if cell is None or cell[0] < 2 or cell[1] < 2:
        return Choice("halfblock", "cell size in pixels unknown")
    regs = caps.colour_registers or 256
    if wanted == "auto":
        if caps.sixel and regs >= 256:
            return Choice("sixel", "", cell, regs, caps.sixel_max_wh)
        if caps.kitty:
            return Choice("kitty", "", cell)
        if caps.sixel:
            return Choice("halfblock", f"sixel with only {regs} colour registers")
        return Choice("halfblock", "no sixel or kitty graphics")
    if wanted == "sixel":
        note = "" if caps.sixel else "asked for; the terminal does not list sixel"
        return Choice("sixel", note, cell, regs, caps.sixel_max_wh)
    if wanted == "kitty":
        note = "" if caps.kitty else "asked for; the terminal did not answer the kitty query"
        return Choice("kitty", note, cell)
    raise ValueError(f"--render {wanted!r}: expected auto, halfblock, sixel or kitty")


def read_replies(fd: int, deadline: float, sentinel=_DA1) -> tuple[bytes, bool]:
    """Bytes from ``fd`` until the sentinel's reply has come or ``deadline`` (monotonic)."""
    data = b""
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return data, False
        r, _, _ = select.select([fd], [], [], left)
        if not r:
            return data, False
        chunk = os.read(fd, 4096)
        if not chunk:
            return data, False
        data += chunk
        if sentinel.search(data):
            return data, True


def probe_tty(fd_in: int, fd_out: int, timeout: float | None = None) -> Caps:
    """Ask the terminal; raw mode only for the probe, input left as it was found. Replies
    that come after the deadline are thrown away (they must not reach the app as keys)."""
    import termios
    import tty

    if timeout is None:
        timeout = float(os.environ.get("TUILABEL_PROBE_TIMEOUT", DEFAULT_TIMEOUT))
    saved = termios.tcgetattr(fd_in)
    t0 = time.monotonic()
    try:
        tty.setraw(fd_in, termios.TCSANOW)
        os.write(fd_out, QUERIES)
        data, done = read_replies(fd_in, t0 + timeout)
        if not done:
            time.sleep(0.05)
            termios.tcflush(fd_in, termios.TCIFLUSH)
    finally:
        termios.tcsetattr(fd_in, termios.TCSANOW, saved)
    caps = parse(data) if done else Caps(raw=data)
    caps.seconds = time.monotonic() - t0
    return caps


def _terminal_fds() -> tuple[int, int] | None:
    import sys

    try:
        fd_in, fd_out = sys.stdin.fileno(), sys.stdout.fileno()
        if os.isatty(fd_in) and os.isatty(fd_out):
            return fd_in, fd_out
    except (AttributeError, OSError, ValueError):  # stdin or stdout not a file (tests, pipes)
        pass
    return None


def require_terminal(wanted: str) -> None:
    """``--render sixel|kitty`` needs a terminal on stdin and stdout: one line if not."""
    if wanted in ("sixel", "kitty") and _terminal_fds() is None:
        raise TuilabelError(
            f"--render {wanted}: stdin and stdout are not a terminal to draw images in"
        )


def probe(wanted: str, env: dict[str, str] | None = None) -> Choice:
    """The renderer for ``--render wanted`` in the terminal on stdin/stdout."""
    env = dict(os.environ if env is None else env)
    if wanted == "halfblock" or in_multiplexer(env):
        return choose(wanted, None, env)
    require_terminal(wanted)
    fds = _terminal_fds()
    if fds is None:
        return choose(wanted, None, env)
    fd_in, fd_out = fds
    caps = probe_tty(fd_in, fd_out)
    return choose(wanted, caps, env, window_pixels(fd_out))
