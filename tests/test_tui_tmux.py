"""The real command in a real terminal (tmux): keys in, screen and files out."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
from tui_helpers import sample_copy

from tuilabel.core.labels import read_labels
from tuilabel.core.schema import read_schema

pytestmark = pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")


class Tmux:
    def __init__(self, name: str, cmd: list[str], cwd, size=(160, 48)) -> None:
        self.name = name
        env = {**os.environ, "TERM": "xterm-256color"}
        subprocess.run(["tmux", "kill-session", "-t", name], capture_output=True)
        subprocess.run(
            [
                "tmux",
                "new-session",
                "-d",
                "-s",
                name,
                "-x",
                str(size[0]),
                "-y",
                str(size[1]),
                "-c",
                str(cwd),
                " ".join(cmd),
            ],
            check=True,
            env=env,
        )

    def keys(self, *keys: str) -> None:
        for k in keys:
            subprocess.run(["tmux", "send-keys", "-t", self.name, k], check=True)
            time.sleep(0.05)

    def screen(self) -> str:
        return subprocess.run(
            ["tmux", "capture-pane", "-p", "-t", self.name], capture_output=True, text=True
        ).stdout

    def wait_for(self, *texts: str, timeout: float = 30.0) -> str:
        """The screen, once any of ``texts`` is on it."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            screen = self.screen()
            if any(t in screen for t in texts):
                return screen
            time.sleep(0.2)
        raise AssertionError(f"{texts!r} not on screen after {timeout} s:\n{self.screen()}")

    def pid(self) -> int:
        out = subprocess.run(
            ["tmux", "list-panes", "-t", self.name, "-F", "#{pane_pid}"],
            capture_output=True,
            text=True,
        ).stdout
        return int(out.split()[0])

    def alive(self) -> bool:
        return (
            subprocess.run(["tmux", "has-session", "-t", self.name], capture_output=True).returncode
            == 0
        )

    def kill(self) -> None:
        subprocess.run(["tmux", "kill-session", "-t", self.name], capture_output=True)


def _cmd(video) -> list[str]:
    return [sys.executable, "-m", "tuilabel", "label", str(video), "--annotator", "e2e"]


def _wait_gone(t: Tmux, timeout: float = 15.0) -> None:
    end = time.monotonic() + timeout
    while t.alive() and time.monotonic() < end:
        time.sleep(0.2)
    assert not t.alive(), t.screen()


def test_label_track_quit_in_tmux(tmp_path):
    video = sample_copy(tmp_path)
    t = Tmux(f"tuilabel-e2e-{os.getpid()}", _cmd(video), tmp_path)
    try:
        t.wait_for("frame 0/119")
        t.keys("Space", "k", "k", "k", "k", "Space", "k", "k", "k", "k", "k", "k", "Space")
        t.wait_for("2:")  # the third point is listed in the side panel
        t.keys("t")
        # Tracking done: the status says how it ended; the view is on its last frame.
        screen = t.wait_for("| tracking stopped", "| tracked ", timeout=60)
        assert "frame 0/119" not in screen
        t.keys("q")
        _wait_gone(t)
    finally:
        t.kill()
    labels = read_labels(tmp_path / "trail.e2e.labels.csv")
    assert len(labels[0].paths[0]) == 3 and len(labels) > 5
    assert read_schema(tmp_path / "schema.csv")[0].annotator == "e2e"


def test_hangup_saves_everything(tmp_path):
    video = sample_copy(tmp_path)
    t = Tmux(f"tuilabel-hup-{os.getpid()}", _cmd(video), tmp_path)
    try:
        t.wait_for("frame 0/119")
        t.keys("Space", "k", "k", "k", "Space")
        t.wait_for("1:")
        os.kill(t.pid(), signal.SIGHUP)  # as a dropped SSH connection does
        _wait_gone(t)
    finally:
        t.kill()
    labels = read_labels(tmp_path / "trail.e2e.labels.csv")
    assert len(labels[0].paths[0]) == 2
    assert not (tmp_path / "trail.e2e.labels.csv.journal").exists()


def test_bad_video_gives_one_line(tmp_path):
    bad = tmp_path / "x.mp4"
    bad.write_text("nope")
    out = subprocess.run(_cmd(bad), capture_output=True, text=True, timeout=30)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "cannot open as a video" in out.stderr
