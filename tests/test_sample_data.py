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
from tuilabel.synth.sample import ANNOTATORS, NAME, SPEC, label_file
from tuilabel.synth.writer import camera_csv, truth_labels

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def test_sample_clip_is_small_and_as_specified():
    video = SAMPLE / f"{NAME}.mp4"
    assert video.stat().st_size < 10 * 1024 * 1024
    src = open_frames(video)
    assert src.info.size_wh == (1280, 720) and src.info.frame_count == SPEC.n_frames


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
    assert all(r.video == f"{NAME}.mp4" and r.frames == SPEC.n_frames for r in rows)
    assert all(np.isfinite(r.active_seconds) and r.active_seconds > 0 for r in rows)
