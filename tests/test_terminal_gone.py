"""A labeler whose terminal goes away without a hang-up signal saves and leaves."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import shutil
import struct
import subprocess
import termios
import time
from pathlib import Path

import pytest

from tuilabel.core.labels import read_labels

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "trail.mp4"


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.skipif(shutil.which("tuilabel") is None, reason="the tuilabel command is needed")
def test_closing_the_pty_under_a_labeler_saves_and_exits_without_burning_cpu(tmp_path):
    """Started on a pty in a session of its own (no controlling terminal: no SIGHUP when
    the pty goes), a point placed, the pty's master closed: the labeler sees its terminal
    gone, saves the label file and exits 0, using next to no CPU meanwhile (Textual's input
    loop alone polled the dead terminal at a full core, for as long as nobody killed it)."""
    shutil.copy(SAMPLE, tmp_path)
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 45, 160, 0, 0))
    env = {**os.environ, "TERM": "xterm-256color", "TUILABEL_PROBE_TIMEOUT": "0.2"}
    proc = subprocess.Popen(
        [shutil.which("tuilabel"), "label", "trail.mp4", "--annotator", "a"],
        cwd=tmp_path, stdin=slave, stdout=slave, stderr=slave, env=env, start_new_session=True,
    )  # fmt: skip
    os.close(slave)
    try:
        end = time.monotonic() + 4.0
        while time.monotonic() < end:
            if select.select([master], [], [], 0.05)[0]:
                if b"\x1b[?2026$p" in os.read(master, 1 << 20):
                    os.write(master, b"\x1b[?2026;2$y")
        os.write(master, b" ")  # a point at the cursor
        time.sleep(0.5)
        cpu_before = _cpu_seconds(proc.pid)
        os.close(master)
        master = None
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            time.sleep(0.05)
        else:
            pytest.fail(
                f"still running 10 s after its terminal went ({_cpu_seconds(proc.pid)} s CPU)"
            )
        proc.returncode = os.waitstatus_to_exitcode(status)
    finally:
        if proc.returncode is None:
            proc.kill()
            proc.wait()
        if master is not None:
            os.close(master)
    assert proc.returncode == 0
    assert usage.ru_utime + usage.ru_stime - cpu_before < 1.5  # saved and left; no spin
    labels = read_labels(tmp_path / "trail.a.labels.csv")
    assert sorted(labels.frames) == [0] and len(labels[0].paths[0]) == 1
