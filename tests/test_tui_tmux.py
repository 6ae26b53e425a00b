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
from tuilabel.tui.widgets import STATUS_ROWS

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
                # A tmux server started before (by a person, another test) gives its
                # sessions its own environment: the test's cache folder is set here.
                "-e",
                f"XDG_CACHE_HOME={os.environ.get('XDG_CACHE_HOME', '')}",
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
        # Tracking done: the status says how it ended; the review that follows it (on by
        # default) plays the run back from its start and rests on its last frame.
        t.wait_for("| tracking stopped", "| tracked ", timeout=60)
        end = time.monotonic() + 30
        while "| ready |" not in (screen := t.screen()) and time.monotonic() < end:
            time.sleep(0.2)
        assert "| ready |" in screen and "frame 0/119" not in screen, screen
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


def _run(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tuilabel", *args], capture_output=True, text=True, cwd=cwd,
        timeout=60,
    )  # fmt: skip


def test_track_and_a_second_labeler_beside_an_open_labeler_are_refused(tmp_path):
    video = sample_copy(tmp_path)
    labels = tmp_path / "trail.e2e.labels.csv"
    t = Tmux(f"tuilabel-lock-{os.getpid()}", _cmd(video), tmp_path)
    try:
        t.wait_for("frame 0/119")
        t.keys("e", "e", "e", "Enter")
        t.wait_for("2:")
        out = _run("track", str(video), "--labels", str(labels), "--frames", "5", cwd=tmp_path)
        assert out.returncode == 2 and out.stderr.count("\n") == 1
        assert f"{labels}: is open in a labeler, pid {t.pid()}" in out.stderr
        second = _run("label", str(video), "--annotator", "e2e", cwd=tmp_path)
        assert second.returncode == 2 and "is open in a labeler, pid" in second.stderr
        t.keys("q")
        _wait_gone(t)
    finally:
        t.kill()
    saved = read_labels(labels)
    assert sorted(saved.frames) == [0] and len(saved[0].paths[0]) == 3  # the labeler's, whole
    # An edit, then kill -9: the next start has it, and holds the lock again.
    t = Tmux(f"tuilabel-kill-{os.getpid()}", _cmd(video), tmp_path)
    try:
        t.wait_for("frame 0/119")
        t.keys("g", "5", "0", "Enter")
        t.wait_for("frame 50/119")
        t.keys("e", "e", "Enter")
        t.wait_for("1:   ")  # the second point in the side panel: it is journaled
        os.kill(t.pid(), signal.SIGKILL)
        _wait_gone(t)
    finally:
        t.kill()
    t = Tmux(f"tuilabel-again-{os.getpid()}", _cmd(video), tmp_path)
    try:
        t.wait_for("frame 0/119")
        second = _run("label", str(video), "--annotator", "e2e", cwd=tmp_path)
        assert second.returncode == 2 and "is open in a labeler, pid" in second.stderr
        t.keys("q")
        _wait_gone(t)
    finally:
        t.kill()
    saved = read_labels(labels)
    assert sorted(saved.frames) == [0, 50] and len(saved[50].paths[0]) == 2


def test_a_torn_journal_heals_across_two_crashes(tmp_path):
    video = sample_copy(tmp_path)
    labels = tmp_path / "trail.e2e.labels.csv"
    journal = tmp_path / "trail.e2e.labels.csv.journal"
    xy = [[640, 719], [640, 600]]
    entry = {"frames": {"0": [{"xy": xy, "ids": [0, 1], "source": "manual", "width": None}]}}
    import json

    journal.write_text(json.dumps(entry) + "\n" + '{"frames": {"7": [{"xy": [[1, 2')
    for round_ in range(2):
        t = Tmux(f"tuilabel-torn{round_}-{os.getpid()}", _cmd(video), tmp_path)
        try:
            t.wait_for("frame 0/119")
            t.keys(".", ".", ".", "e", "e", "Enter")
            t.wait_for(f"{2 * round_ + 1}:   ")  # the round's second point: journaled
            os.kill(t.pid(), signal.SIGKILL)
            _wait_gone(t)
        finally:
            t.kill()
        assert journal.exists()
    out = _run("track", str(video), "--labels", str(labels), "--from", "3", "--frames", "2",
               cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr
    saved = read_labels(labels)
    assert saved[0].paths[0].points == ((640.0, 719.0), (640.0, 600.0))
    # Two points a round, none lost; the torn edit (frame 7) was never committed.
    assert len(saved[3].paths[0]) == 4 and 7 not in saved
    assert {4, 5} <= set(saved.frames) and not journal.exists()


BAD_ROWS = (
    "frame,path,point,x,y,source,pid\n"
    "0,0,0,200,170,manual,0\n"
    "0,0,1,205,120,manual,1\n"
    "5,0,0,-245.6,179,tracked,100\n"  # outside the frame: what issue 9's blend once wrote
    "5,0,1,210,120,tracked,101\n"
    "7,0,0,oops,170,manual,0\n"
)


def test_a_file_with_bad_rows_is_named_then_opened_without_them_when_asked(tmp_path):
    """Issue 9: the labeler names the bad rows, asks, and on "y" opens the file with them
    moved to a side file (never silently); the good rows are all there."""
    video = sample_copy(tmp_path)
    label = tmp_path / "trail.e2e.labels.csv"
    label.write_text(BAD_ROWS)
    # Not a terminal: the one-line error says how.
    out = subprocess.run(_cmd(video), capture_output=True, text=True, timeout=30, cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "2 bad row(s): line 4:" in out.stderr and "--drop-bad-rows" in out.stderr
    assert label.read_text() == BAD_ROWS
    t = Tmux(f"tuilabel-bad-{os.getpid()}", _cmd(video), tmp_path)
    try:
        screen = t.wait_for("[y/N]")
        assert "2 bad row(s): line 4: point (-245.6, 179)" in screen.replace("\n", "")
        t.keys("y", "Enter")
        t.wait_for("2 bad row(s) set aside in")
        t.keys("q")
        _wait_gone(t)
    finally:
        t.kill()
    kept = read_labels(label, (1280, 720))
    assert sorted(kept.frames) == [0, 5] and len(kept[0].paths[0]) == 2
    assert kept[5].paths[0].ids == (101,)
    side = (tmp_path / "trail.e2e.labels.csv.bad-rows.csv").read_text().splitlines()
    assert side[0] == "file_line,why,frame,path,point,x,y,source,pid"
    assert side[1].startswith("4,") and side[1].endswith(",5,0,0,-245.6,179,tracked,100")
    assert side[2] == "6,x 'oops' is not a number,7,0,0,oops,170,manual,0"


def test_keys_typed_fast_after_go_to_are_not_lost(tmp_path):
    """'g 50 enter e e' typed 20 ms apart: the two points land on frame 50 (with the go-to
    dialog of old, the keys after enter went to the closing dialog and were lost)."""
    video = sample_copy(tmp_path)
    t = Tmux(f"tuilabel-fast-{os.getpid()}", _cmd(video), tmp_path)
    try:
        t.wait_for("frame 0/119")
        for k in ("g", "5", "0", "Enter", "e", "e"):
            subprocess.run(["tmux", "send-keys", "-t", t.name, k], check=True)
            time.sleep(0.02)
        t.wait_for("frame 50/119")
        t.wait_for("1:   ")  # the second point, in the side panel
        assert "[manual]" in t.screen()
        t.keys("q")
        _wait_gone(t)
    finally:
        t.kill()
    labels = read_labels(tmp_path / "trail.e2e.labels.csv")
    assert sorted(labels.frames) == [50] and len(labels[50].paths[0]) == 2


def _cells(captured: str) -> list[list[tuple[str, int | None, int | None]]]:
    """tmux capture-pane -e output -> rows of (char, fg, bg) with 256-colour indices."""
    import re

    rows = []
    for line in captured.split("\n"):
        fg = bg = None
        row = []
        for m in re.finditer(r"\x1b\[([0-9;]*)m|([^\x1b])", line):
            if m.group(2) is not None:
                row.append((m.group(2), fg, bg))
                continue
            params = [int(p) if p else 0 for p in m.group(1).split(";")]
            i = 0
            while i < len(params):
                p = params[i]
                if p == 0:
                    fg = bg = None
                elif p in (38, 48) and i + 2 < len(params) and params[i + 1] == 5:
                    if p == 38:
                        fg = params[i + 2]
                    else:
                        bg = params[i + 2]
                    i += 2
                elif p == 39:
                    fg = None
                elif p == 49:
                    bg = None
                i += 1
        rows.append(row)
    return rows


def test_half_blocks_show_the_frame_cell_exact(tmp_path):
    """The frame view's cells, written by the labeler itself (not Textual's compositor), are
    the frame: every sampled cell's two colours are those of the frame's two pixels."""
    import cv2

    from tuilabel.tui.halfblock import HALF, xterm256
    from tuilabel.tui.overlay import Fit, frame_image

    video = sample_copy(tmp_path)
    cols, rows = 160, 45
    t = Tmux("tl-cells", ["env", "-u", "COLORTERM", *_cmd(video)], tmp_path, size=(cols, rows))
    try:
        t.wait_for("half blocks")
        time.sleep(1.0)
        cap = subprocess.run(
            ["tmux", "capture-pane", "-e", "-p", "-t", t.name], capture_output=True, text=True
        ).stdout
        cells = _cells(cap)
        ok, bgr = cv2.VideoCapture(str(video)).read()
        assert ok
        view = (cols - 34, (rows - 1 - STATUS_ROWS) * 2)
        fit = Fit((1280, 720), view)
        want = xterm256(frame_image(bgr, fit))
        ox, oy = fit.offset
        iw, ih = fit.image_wh
        checked = 0
        for cy in range((oy + int(ih * 0.62)) // 2, (oy + int(ih * 0.95)) // 2):
            for cx in range(ox + 2, ox + int(iw * 0.3)):
                ch, fg, bg = cells[cy][cx]
                assert ch == HALF
                assert (fg, bg) == (want[2 * cy, cx], want[2 * cy + 1, cx]), (cx, cy)
                checked += 1
        assert checked > 300
    finally:
        t.kill()
