"""bench/session.py: a person's label file of a real walk scored against its truth, the
figures checked against the band areas worked by hand."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from tuilabel.core.labels import FrameLabel, Labels, PathLabel, write_labels
from tuilabel.core.schema import SchemaRow, write_schema

BENCH = Path(__file__).resolve().parents[1] / "bench"
SIZE = (848, 480)
HORIZON = 150 * 480 / 720  # the labeler's path shape for 848x480 (thesis values, scaled)
WIDTH = 300 * 848 / 1280


def _script():
    spec = importlib.util.spec_from_file_location("session_bench", BENCH / "session.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _band_area(y0: float, y1: float) -> float:
    """Area of the band around a vertical centre line from row y0 up to y1 (y0 > y1): its
    width falls linearly to nothing at the horizon, so the area is a trapezoid's."""
    w = lambda y: WIDTH * (y - HORIZON) / (SIZE[1] - HORIZON)  # noqa: E731
    return (y0 - y1) * (w(y0) + w(y1)) / 2


def _frames(lines: dict[int, list[tuple[float, float]]], keyframes=(0,)) -> Labels:
    return Labels(
        {
            f: FrameLabel.placed(
                [
                    PathLabel(
                        tuple(pts),
                        tuple(range(len(pts))),
                        "manual" if f in keyframes else "tracked",
                    )
                ]
            )
            for f, pts in lines.items()
        }
    )


def _truth_folder(tmp_path: Path, n: int = 10) -> Path:
    """A walk whose true centre line is x = 400 from the bottom row up to row 279, every
    frame; its dense line every 8 rows, as bench/walk_truth.py writes it."""
    folder = tmp_path / "truth"
    folder.mkdir()
    rows = ["frame,y,x,left,right"]
    for f in range(n):
        rows += [f"{f},{y},400,350,450" for y in np.arange(479, 278, -8.0)]
    (folder / "path-walk-a.centre.csv").write_text("\n".join(rows) + "\n")
    write_labels(
        folder / "path-walk-a.truth.csv", _frames({f: [(400, 479), (400, 279)] for f in range(n)})
    )
    return folder


def test_a_line_off_by_d_and_a_line_past_the_truths_top_score_as_worked_by_hand(tmp_path):
    """Shifted 10 px, the two bands overlap in (w - 10) of every row's w + 10: IoU is the
    ratio of those trapezoids. Running on 80 rows above the truth's top (a person who sees
    further than the scan), the line's band holds the truth's: IoU as bench/effort.py is
    their area ratio, and cut at the truth's top it is 1."""
    mod = _script()
    folder = _truth_folder(tmp_path)
    truth, dense = mod.real_truth("path-walk-a", folder)
    whole = _band_area(479, 279)

    shifted = _frames({f: [(410, 479), (410, 279)] for f in range(10)}, keyframes=(0, 5))
    s = mod.score(shifted, truth, dense, SIZE)
    by_hand = (whole - 10 * 200) / (whole + 10 * 200)
    assert s["iou"] == pytest.approx(by_hand, abs=1e-6)
    assert s["iou_cut"] == pytest.approx(by_hand, abs=1e-6)
    assert s["keyframes_per_100"] == pytest.approx(20.0) and s["frames"] == 10
    for r, v in s["offsets"].items():
        assert v == pytest.approx(np.full(10, 10.0)), r

    further = _frames({f: [(400, 479), (400, 199)] for f in range(10)})
    s = mod.score(further, truth, dense, SIZE)
    assert s["iou"] == pytest.approx(whole / _band_area(479, 199), abs=1e-6)
    assert s["iou_cut"] == pytest.approx(1.0, abs=1e-9)

    missing = _frames({f: [(400, 479), (400, 279)] for f in range(5)})  # frames 5-9 unlabeled
    s = mod.score(missing, truth, dense, SIZE)
    assert s["iou"] == pytest.approx(0.5, abs=1e-6) and s["iou_cut"] == pytest.approx(0.5)


def test_the_command_prints_the_figures_and_the_schema_row(tmp_path, capsys):
    mod = _script()
    folder = _truth_folder(tmp_path)
    labels = tmp_path / "path-walk-a.ann.labels.csv"
    write_labels(labels, _frames({f: [(410, 479), (410, 279)] for f in range(10)}))
    others = [  # the same annotator's other video, another annotator's row of this one
        SchemaRow("ann", "path-walk-b.mp4", 20, 20, 1, 9.0, keys=9),
        SchemaRow("bob", "path-walk-a.mp4", 10, 10, 1, 9.0, keys=9),
    ]
    write_schema(
        tmp_path / "schema.csv",
        [SchemaRow("ann", "path-walk-a.mp4", 10, 10, 1, 2.5, keys=4), *others],
    )
    mod.main([str(labels), "--truth", str(folder)])
    out = capsys.readouterr().out
    assert out.count("schema (") == 1 and "path-walk-b.mp4" not in out
    assert "keyframes 10.00 per 100" in out
    assert "row 475: off the true centre by 10.0 px" in out
    assert "0.250 s active, 0.40 keys a frame, x thesis 1.24" in out
    with pytest.raises(SystemExit, match="not a label file of path-walk-a or path-walk-b"):
        mod.main([str(tmp_path / "other.ann.labels.csv"), "--truth", str(folder)])
    bad = tmp_path / "path-walk-a.bad.labels.csv"
    bad.write_text("frame,path,point,x,y,source,pid\n0,0,0,abc,1,manual,0\n")
    with pytest.raises(SystemExit, match=r"bad.labels.csv: 1 bad row\(s\): line 2: x 'abc'"):
        mod.main([str(bad), "--truth", str(folder)])
