"""Make the bundled ``sample_data/``: a short generated walk, its truth, two simulated
annotators' label files and a schema file.

    python -m tuilabel.synth.sample [OUT_DIR] [--labels-only]   (default: sample_data)

``--labels-only`` keeps the clip and truth in OUT_DIR and remakes the label files and the
schema from them (they depend on the tracker's and the annotator's version).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..core.frames import open_frames
from ..core.labels import read_labels, write_labels
from ..core.lk import TrackConfig
from ..core.schema import SchemaRow, schema_path, write_schema
from .annotator import Habits, SimulatedAnnotator
from .walk import TrailWalk, WalkSpec
from .writer import walk_files, write_walk

NAME = "trail"
SPEC = WalkSpec(seconds=4.0, fps=30.0, size_wh=(1280, 720), seed=7, curves=True, glare=True)
BITRATE = 12_000_000
#: Two simulated people: a careful one and a quicker one with a looser eye.
ANNOTATORS = {
    "alice": Habits(seed=1, points=8, noise_px=2.0, tolerance_px=10.0, track_frames=30),
    "bob": Habits(seed=2, points=6, noise_px=4.0, tolerance_px=14.0, track_frames=45),
}
ISSUES = {"alice": ("curves", "glare"), "bob": ("glare",)}
#: A second, smaller clip with a fork (two paths), labeled by alice.
FORK_NAME = "fork"
FORK_SPEC = WalkSpec(seconds=4.0, fps=30.0, size_wh=(640, 360), seed=8, fork=True)
FORK_BITRATE = 4_000_000
FORK_ISSUES = ("two_paths",)
#: Simulated active time: a keystroke every 0.35 s, plus 3 s to look at each keyframe.
SECONDS_PER_KEY = 0.35
SECONDS_PER_KEYFRAME = 3.0


def label_file(folder: Path, video_stem: str, annotator: str) -> Path:
    """The labeler's default label file of ``annotator`` for a video (README: file names)."""
    return folder / f"{video_stem}.{annotator}.labels.csv"


def make_sample(out_dir: str | Path = "sample_data", labels_only: bool = False) -> list[Path]:
    out = Path(out_dir)
    written: list[Path] = []
    rows: list[SchemaRow] = []
    clips = (
        (NAME, SPEC, BITRATE, ANNOTATORS, ISSUES),
        (
            FORK_NAME,
            FORK_SPEC,
            FORK_BITRATE,
            {"alice": ANNOTATORS["alice"]},
            {"alice": FORK_ISSUES},
        ),
    )
    for name, spec, bitrate, annotators, issues in clips:
        files = (
            walk_files(out, name) if labels_only else write_walk(spec, out, name, bitrate=bitrate)
        )
        truth = read_labels(files.truth)
        walk = TrailWalk(spec)
        dense = walk.dense_paths() if spec.fork else walk.dense_truth()
        written += [files.video, files.truth, files.camera]
        with open_frames(files.video) as src:
            for who, habits in annotators.items():
                annotator = SimulatedAnnotator(habits, TrackConfig.robust(), dense)
                labels, effort = annotator.label(src, truth)
                path = label_file(out, name, who)
                write_labels(path, labels)
                written.append(path)
                keys_time = effort.keystrokes * SECONDS_PER_KEY
                seconds = keys_time + effort.keyframes * SECONDS_PER_KEYFRAME
                rows.append(
                    SchemaRow(
                        who,
                        files.video.name,
                        src.info.frame_count,
                        len(labels),
                        len(labels.keyframes()),
                        round(seconds, 1),
                        issues[who],
                        "simulated annotator (tuilabel.synth.annotator)",
                        effort.keystrokes,
                    )
                )
    write_schema(schema_path(out), rows)
    written.append(schema_path(out))
    return written


if __name__ == "__main__":  # pragma: no cover
    args = [a for a in sys.argv[1:] if a != "--labels-only"]
    for p in make_sample(args[0] if args else "sample_data", "--labels-only" in sys.argv):
        print(p, p.stat().st_size)
