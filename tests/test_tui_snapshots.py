"""SVG snapshots of the main screens (pytest-textual-snapshot; update with
``pytest --snapshot-update`` after a deliberate change of look)."""

from __future__ import annotations

import shutil

import pytest
from tui_helpers import SAMPLE, wait_hints

from tuilabel.tui.app import make_app

SIZE = (120, 40)


@pytest.fixture
def sample(tmp_path):
    shutil.copy(SAMPLE / "trail.mp4", tmp_path / "trail.mp4")
    shutil.copy(SAMPLE / "trail.alice.labels.csv", tmp_path / "trail.alice.labels.csv")
    return tmp_path


def test_labeling_screen(snap_compare, sample):
    app = make_app(sample / "trail.mp4", "alice")
    assert snap_compare(app, press=["tab", "tab"], terminal_size=SIZE, run_before=wait_hints)


def test_help_screen(snap_compare, sample):
    app = make_app(sample / "trail.mp4", "alice")
    assert snap_compare(app, press=["question_mark"], terminal_size=SIZE, run_before=wait_hints)


def test_issues_screen(snap_compare, sample):
    app = make_app(sample / "trail.mp4", "alice")
    # The frames' suggestions (glare, bright spots) come pre-ticked and marked; space ticks
    # the first row, curves.
    assert snap_compare(app, press=["i", "space"], terminal_size=SIZE, run_before=wait_hints)


def test_video_list(snap_compare, sample):
    app = make_app(sample, "alice")
    assert snap_compare(app, terminal_size=SIZE, run_before=wait_hints)
