"""The bundled sample data: regenerated from its seed it matches what is committed, and every
file in it loads."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tuilabel.core.frames import open_frames
from tuilabel.core.labels import format_labels, read_labels
from tuilabel.core.schema import read_schema
from tuilabel.synth import TrailWalk
from tuilabel.synth.sample import ANNOTATORS, FORK_NAME, FORK_SPEC, NAME, SPEC, label_file
from tuilabel.synth.writer import camera_csv, truth_labels

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def test_sample_clip_is_small_and_as_specified():
    video = SAMPLE / f"{NAME}.mp4"
    assert sum(f.stat().st_size for f in SAMPLE.iterdir()) < 10 * 1024 * 1024  # all of it
    src = open_frames(video)
    assert src.info.size_wh == (1280, 720) and src.info.frame_count == SPEC.n_frames


def test_the_fork_clip_regenerates_and_its_labels_hold_both_paths():
    walk = TrailWalk(FORK_SPEC)
    assert (SAMPLE / f"{FORK_NAME}.truth.csv").read_text() == format_labels(truth_labels(walk))
    src = open_frames(SAMPLE / f"{FORK_NAME}.mp4")
    assert src.info.size_wh == FORK_SPEC.size_wh and src.info.frame_count == FORK_SPEC.n_frames
    assert cv2.PSNR(src.read(60), walk.frame(60)) > 24
    truth = read_labels(SAMPLE / f"{FORK_NAME}.truth.csv")
    labels = read_labels(label_file(SAMPLE, FORK_NAME, "alice"), FORK_SPEC.size_wh)
    two = [f for f in truth.frames if len(truth[f].paths) == 2]
    assert len(two) > FORK_SPEC.n_frames / 2
    assert sum(len([p for p in labels[f].paths if len(p)]) == 2 for f in two) > 0.9 * len(two)
    row = [r for r in read_schema(SAMPLE / "schema.csv") if r.video == f"{FORK_NAME}.mp4"]
    assert len(row) == 1 and "two_paths" in row[0].issues


def test_regenerating_from_the_seed_matches_the_commit():
    walk = TrailWalk(SPEC)
    # Truth and camera are computed, not encoded: they must match to the byte.
    assert (SAMPLE / f"{NAME}.truth.csv").read_text() == format_labels(truth_labels(walk))
    assert (SAMPLE / f"{NAME}.camera.csv").read_text() == camera_csv(walk)
    # The video went through a lossy encoder whose bytes may differ between FFmpeg builds,
    # so compare pictures: the committed frames must be the rendered ones, up to coding noise.
    src = open_frames(SAMPLE / f"{NAME}.mp4")
    for k in (0, 37, 119):
        psnr = cv2.PSNR(src.read(k), walk.frame(k))
        assert psnr > 24, (k, psnr)
    other = TrailWalk(type(SPEC)(**{**SPEC.__dict__, "seed": SPEC.seed + 1})).frame(37)
    assert cv2.PSNR(src.read(37), other) < 20  # and a different seed is a different walk


@pytest.mark.parametrize("who", sorted(ANNOTATORS))
def test_annotator_label_files_load(who):
    labels = read_labels(label_file(SAMPLE, NAME, who), (1280, 720))
    assert len(labels) == SPEC.n_frames and labels.keyframes()[0] == 0


def test_schema_loads():
    rows = read_schema(SAMPLE / "schema.csv")
    assert {r.annotator for r in rows} == set(ANNOTATORS)
    trail = [r for r in rows if r.video == f"{NAME}.mp4"]
    assert {r.annotator for r in trail} == set(ANNOTATORS)
    assert all(r.frames == SPEC.n_frames for r in trail)
    assert all(np.isfinite(r.active_seconds) and r.active_seconds > 0 for r in rows)
