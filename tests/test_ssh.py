"""The labeler over a real SSH link: OpenSSH's server on 127.0.0.1 with throw-away keys,
reached through a relay limited to 10 Mbit/s and 40 ms round trip (bench/sshlink.py), with
``ssh -tt`` running ``tuilabel label`` in a pty on the server. What a user does there works:
the frame is drawn, points are placed, frames stepped, playback stopped by a key, and quitting
saves the label file. (How fast: bench/ssh.py.)"""

from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path

import pytest
from tui_helpers import SAMPLE

from tuilabel.core.labels import read_labels

BENCH = Path(__file__).resolve().parents[1] / "bench"
sys.path.insert(0, str(BENCH))

import sshlink  # noqa: E402
from render import SYNC_END, Pty  # noqa: E402

pytestmark = pytest.mark.skipif(sshlink.missing() is not None, reason=str(sshlink.missing()))


@pytest.fixture(scope="module")
def link():
    try:
        made = sshlink.SshLink()
    except RuntimeError as e:  # e.g. no privilege-separation folder for a non-root sshd
        pytest.skip(f"cannot start sshd here: {e}")
    yield made
    made.close()


def _until(term: Pty, needle: bytes, timeout: float = 30.0) -> bytes:
    got, end = b"", time.monotonic() + timeout
    while time.monotonic() < end:
        got += term.read(0.1)
        if needle in got:
            return got
    raise AssertionError(f"{needle!r} not seen over ssh in {timeout} s; last bytes {got[-300:]!r}")


@pytest.mark.parametrize("compress", [True, False], ids=["ssh-C", "ssh"])
def test_label_over_ssh(link, tmp_path, compress):
    video = tmp_path / "trail.mp4"
    shutil.copy(SAMPLE / "trail.mp4", video)
    remote = (
        f"cd {tmp_path} && XDG_CACHE_HOME={tmp_path}/cache exec {sys.executable} -m tuilabel "
        "label trail.mp4 --annotator ssh --render auto"
    )
    term = Pty(link.command(remote, compress), (160, 45), tmp_path)
    try:
        # No graphics answer from this pty: half blocks, said on the status bar; then the
        # frame, drawn (the status bar may come first).
        screen = _until(term, b"half blocks (the terminal did not answer)")
        if "▀".encode() not in screen:
            _until(term, "▀".encode())
        for k in b" kkkk kkkk ":
            term.key(bytes([k]), settle=0.05)
        ms, nbytes = term.key(b".", settle=0.05)
        assert nbytes > 10_000  # a whole frame's cells came over the link
        os.write(term.fd, b"p")
        _until(term, b"playing")
        got = _until(term, SYNC_END)
        os.write(term.fd, b"p")
        got = _until(term, b"ready")
        assert b"playing" not in got.split(b"ready")[-1]
        os.write(term.fd, b"q")
        end = time.monotonic() + 30
        while term.proc.poll() is None and time.monotonic() < end:
            term.read(0.1)  # keep reading: ssh must write the app's last bytes to leave
        assert term.proc.poll() == 0
    finally:
        if term.proc.poll() is None:
            term.proc.kill()
        os.close(term.fd)
    labels = read_labels(tmp_path / "trail.ssh.labels.csv")
    frame0 = labels[0]
    xy = frame0.paths[0].xy
    assert len(xy) == 3 and (xy[1:, 1] < xy[:-1, 1]).all()  # the points placed over the link


def test_sixel_chosen_over_ssh(link, tmp_path):
    """A sixel terminal at the far end of the link: the probe's answers come back within its
    deadline, ssh forwards the window's size in pixels, the frame goes as a sixel picture."""
    from render import XTERM_SIXEL

    video = tmp_path / "trail.mp4"
    shutil.copy(SAMPLE / "trail.mp4", video)
    remote = (
        f"cd {tmp_path} && XDG_CACHE_HOME={tmp_path}/cache exec {sys.executable} -m tuilabel "
        "label trail.mp4 --annotator ssh"
    )
    term = Pty(link.command(remote, True), (120, 30), tmp_path, (8, 16), XTERM_SIXEL)
    try:
        screen = _until(term, b"\x1bP0;1;0q")  # a sixel image
        screen += _until(term, b"sixel")  # and the status line names the renderer
        assert b"half blocks" not in screen
        os.write(term.fd, b"q")
        end = time.monotonic() + 30
        while term.proc.poll() is None and time.monotonic() < end:
            term.read(0.1)
    finally:
        if term.proc.poll() is None:
            term.proc.kill()
        os.close(term.fd)
