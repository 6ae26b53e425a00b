"""Helpers for the labeler's Pilot and tmux tests."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def sample_copy(tmp_path: Path) -> Path:
    """The sample clip alone (no labels, no schema) in ``tmp_path``."""
    dst = tmp_path / "trail.mp4"
    shutil.copy(SAMPLE / "trail.mp4", dst)
    return dst


async def wait_idle(pilot, screen, timeout: float = 20.0) -> None:
    """Wait until the labeling screen's worker (tracking, blending) is done."""
    waited = 0.0
    await pilot.pause()
    while screen.busy or workers_running(screen):
        await pilot.pause(0.05)
        waited += 0.05
        if waited > timeout:
            pytest.fail(f"worker still running after {timeout} s")


async def listed(pilot, app, columns: slice, timeout: float = 5.0) -> list[list[str]]:
    """The video list's rows as text, once none of their ``columns`` holds "…" any more
    (the figures worked out behind the list; the others column holds one per file, as in
    ``bob 25%, carol …``), or the timeout."""
    waited = 0.0
    while True:
        table = app.screen.query_one("DataTable")
        rows = [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]
        if waited >= timeout or not any("…" in cell for row in rows for cell in row[columns]):
            return rows
        await pilot.pause(0.05)
        waited += 0.05


def workers_running(screen) -> bool:
    return any(w.group == "track" and not w.is_finished for w in screen.workers)


async def wait_hints(pilot, timeout: float = 30.0) -> None:
    """Wait until the background passes (a video's frame hints, the video list's
    suggestions and frame counts) are done."""
    waited = 0.0
    await pilot.pause()
    while any(
        w.group in ("hints", "suggest", "count") and not w.is_finished
        for screen in pilot.app.screen_stack
        for w in screen.workers
    ):
        await pilot.pause(0.05)
        waited += 0.05
        if waited > timeout:
            pytest.fail(f"frame hints still running after {timeout} s")
    await pilot.pause()
