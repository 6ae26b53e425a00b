"""Batch tools: agreement, sweep and knee, statistics, export, overlay — each against an
independent computation."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pandas as pd
import pytest
import scipy.stats
from PIL import Image

from tuilabel.cli import main
from tuilabel.core.agreement import frame_areas, shapely_areas
from tuilabel.core.geometry import PathShape, rasterize
from tuilabel.core.labels import FrameLabel, Labels, PathLabel, write_labels
from tuilabel.core.schema import SchemaRow, write_schema
from tuilabel.tools import stats as st
from tuilabel.tools.agree import find_knee, parse_widths, read_table
from tuilabel.tools.pairs import video_key

THESIS_38 = [
    (100, 0.3183),
    (125, 0.3745),
    (150, 0.4246),
    (175, 0.4652),
    (200, 0.5020),
    (225, 0.5324),
    (250, 0.5604),
    (275, 0.5840),
    (300, 0.6060),
    (325, 0.6246),
    (350, 0.6422),
    (375, 0.6574),
    (400, 0.6718),
    (425, 0.6843),
    (450, 0.6964),
    (475, 0.7069),
    (500, 0.7172),
    (525, 0.7262),
    (550, 0.7350),
    (575, 0.7428),
    (600, 0.7505),
]


# --------------------------------------------------------------------------- IoU


@pytest.mark.parametrize("d", [0.0, 50.0, 120.0, 400.0])
def test_intersection_of_two_parallel_lines_hand_worked(d):
    # Two vertical lines d apart; width 300 at the bottom, 0 at the horizon 150. Row y has
    # intervals of width w(y) = a (y - 150), a = 300/570, that overlap by max(0, w(y) - d).
    a = 300 / 570
    u0 = min(d / a, 570)
    expect = a / 2 * (570**2 - u0**2) - d * (570 - u0)
    la = np.array([[640.0, 720], [640, 150]])
    lb = la + [d, 0]
    res = frame_areas([([la], [lb])], [300], (1280, 720), 150)
    assert res.inter[0, 0] == pytest.approx(expect, rel=1e-12, abs=1e-9)
    assert res.area_a[0, 0] == pytest.approx(0.5 * 300 * 570)
    iou = expect / (2 * 0.5 * 300 * 570 - expect)
    assert res.iou()[0, 0] == pytest.approx(iou)


def _random_frames(rng, n):
    frames = []
    for i in range(n):
        k = int(rng.integers(2, 11))
        ys = np.sort(rng.uniform(130, 720, k))[::-1]
        if i % 5 == 0:
            ys = rng.uniform(100, 720, k)  # folds back: the exact polygon fallback
        xs = rng.uniform(-50, 1330) + np.cumsum(rng.normal(0, 90, k))  # edges too
        a = np.column_stack([xs, ys])
        b = a + rng.normal(0, 40, a.shape)
        b = b[np.argsort(-b[:, 1])] if i % 5 else b
        pa, pb = [a], [b]
        if i % 11 == 0:
            pb = [b, b + [300, 0]]  # two paths in one frame
        if i % 13 == 0:
            pa = []  # one annotator left the frame unlabeled
        frames.append((pa, pb))
    return frames


def test_areas_equal_shapely_on_random_lines_including_curving_and_clipped():
    rng = np.random.default_rng(42)
    frames = _random_frames(rng, 120)
    widths = [100, 250, 300, 475, 600]
    res = frame_areas(frames, widths, (1280, 720), 150)
    for i, (a, b) in enumerate(frames):
        for j, w in enumerate(widths):
            ra, rb, ri = shapely_areas(a, b, PathShape((1280, 720), 150, float(w)))
            assert res.area_a[i, j] == pytest.approx(ra, abs=1e-6)
            assert res.area_b[i, j] == pytest.approx(rb, abs=1e-6)
            assert res.inter[i, j] == pytest.approx(ri, abs=1e-6)


def test_empty_union_counts_zero_or_is_skipped():
    above = np.array([[600.0, 140], [610, 100]])  # wholly above the horizon
    res = frame_areas([([above], [above])], [300], (1280, 720), 150)
    assert res.iou("zero")[0, 0] == 0.0 and np.isnan(res.iou("skip")[0, 0])


# --------------------------------------------------------------------------- knee & widths


def test_knee_of_thesis_table_3_8():
    xs, ys = np.array(THESIS_38).T
    assert find_knee(xs, ys) == (300.0, pytest.approx(0.6060))


def test_knee_command_on_the_thesis_table(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("width,iou\n" + "".join(f"{w},{i}\n" for w, i in THESIS_38))
    assert main(["knee", str(f)]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "knee: width 300, IoU 0.6060"
    assert read_table(f)[0][0] == 100


def test_bad_tables_and_widths(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("width,iou\n100,0.3\n125,abc\n150,0.5\n")
    assert main(["knee", str(f)]) == 2
    assert "t.csv:3: IoU 'abc': expected a number in [0, 1]" in capsys.readouterr().err
    assert list(parse_widths("100:200:50")) == [100, 150, 200]
    assert list(parse_widths("300,400")) == [300, 400]
    with pytest.raises(Exception, match="LO:HI:STEP"):
        parse_widths("100-600")


# --------------------------------------------------------------------------- agree & sweep


@pytest.fixture
def two_annotators(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    la, lb = Labels(), Labels()
    for f in range(6):
        line = np.array([[640.0 + 3 * f, 719], [630, 400], [620, 200]])
        la.set(f, FrameLabel.single(line))
        lb.set(f, FrameLabel.single(line + [20, 0]))
    lb.set(6, FrameLabel.single([[100.0, 700], [120, 300]]))  # only B labeled frame 6
    write_labels(a / "walk.ann.labels.csv", la)
    write_labels(b / "walk.bob.labels.csv", lb)
    write_labels(a / "other.ann.labels.csv", la)  # no partner
    return a, b


def test_agree_folders_paired_by_video(two_annotators, tmp_path, capsys):
    a, b = two_annotators
    out = tmp_path / "pf.csv"
    assert main(["agree", str(a), str(b), "--per-frame", str(out)]) == 0
    text = capsys.readouterr().out
    assert "unpaired:" in text and "other.ann.labels.csv" in text
    rows = out.read_text().splitlines()
    assert rows[0] == "video,frame,iou,area_a,area_b,intersection,union"
    assert len(rows) == 1 + 7 and rows[-1].startswith("walk,6,0.000000")
    # Independent check of one frame by polygons:
    shape = PathShape.for_size((1280, 720))
    la = np.array([[640.0, 719], [630, 400], [620, 200]])
    ra, rb, ri = shapely_areas([la], [la + [20, 0]], shape)
    assert float(rows[1].split(",")[2]) == pytest.approx(ri / (ra + rb - ri), abs=1e-6)
    mean = (6 * ri / (ra + rb - ri)) / 7
    assert f"mean IoU {mean:.4f} over 7 frames" in text


def test_agree_and_sweep_pick_two_annotators_out_of_one_folder(two_annotators, capsys):
    """The labeler leaves every annotator's files beside the videos: --annotators ann bob
    pairs the two out of one folder (the same IoU as their two files given by name; the
    file of a third annotator there is not read), where without it the folder's two files
    of one video are one line; so are names with no files."""
    a, b = two_annotators
    for f in b.iterdir():
        f.rename(a / f.name)
    write_labels(a / "walk.carol.labels.csv", Labels({0: FrameLabel.single([[9.0, 9], [1, 1]])}))
    ann, bob = a / "walk.ann.labels.csv", a / "walk.bob.labels.csv"
    assert main(["agree", str(ann), str(bob)]) == 0
    by_name = capsys.readouterr().out.splitlines()[-1]
    assert main(["agree", str(a), str(a), "--annotators", "ann", "bob"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1] == by_name and "unpaired: " + str(a / "other.ann") in out
    assert main(["sweep", str(a), str(a), "--annotators", "ann", "bob", "--widths", "300"]) == 0
    assert "knee" in capsys.readouterr().out
    assert main(["agree", str(a), str(a)]) == 2
    err = capsys.readouterr().err
    assert "two label files for video 'walk'" in err and "--annotators A_NAME B_NAME" in err
    assert main(["agree", str(a), str(a), "--annotators", "ann", "dan"]) == 2
    assert "no label files of ann and dan of the same video in both" in capsys.readouterr().err


def test_agree_skip_empty_and_bad_input(two_annotators, tmp_path, capsys):
    a, b = two_annotators
    assert main(["agree", str(a / "walk.ann.labels.csv"), str(tmp_path / "nope.csv")]) == 2
    assert "no such label file" in capsys.readouterr().err
    assert main(["agree", str(a / "walk.ann.labels.csv"), str(b)]) == 2
    assert "two label files, or two folders" in capsys.readouterr().err


def test_sweep_writes_table_plot_and_knee(two_annotators, tmp_path, capsys):
    a, b = two_annotators
    table, plot = tmp_path / "s.csv", tmp_path / "s.png"
    assert (
        main(
            [
                "sweep",
                str(a),
                str(b),
                "--widths",
                "100:600:100",
                "-o",
                str(table),
                "--plot",
                str(plot),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "knee:" in out
    rows = table.read_text().splitlines()
    assert rows[0] == "width,iou" and len(rows) == 7
    ious = [float(r.split(",")[1]) for r in rows[1:]]
    assert ious == sorted(ious)  # wider paths agree more
    assert Image.open(plot).size[0] > 300


def test_video_keys():
    from pathlib import Path

    assert video_key(Path("walk.2.ann.labels.csv")) == "walk.2"
    assert video_key(Path("walk.csv")) == "walk"


# --------------------------------------------------------------------------- stats


def _schema(tmp_path):
    rows = []
    minutes = {"l1": [3.0, 5.5, 6.0, 9.5, 15.0], "l2": [1.0, 5.0, 5.2, 4.4]}
    issues = {
        "l1": [(), ("glare",), ("glare", "curves"), (), ("motion_blur",)],
        "l2": [(), (), ("short_path",), ("glare",)],
    }
    for who, ms in minutes.items():
        for i, m in enumerate(ms):
            rows.append(SchemaRow(who, f"v{i}.mp4", 900, 900, 20, m * 60, issues[who][i]))
    f = tmp_path / "schema.csv"
    write_schema(f, rows)
    return f, minutes


def test_statistics_against_numpy_and_scipy(tmp_path):
    f, minutes = _schema(tmp_path)
    data = st.by_annotator(st.load_rows([f]))
    t = st.time_table(data).set_index("annotator")
    for who, ms in minutes.items():
        x = np.array(ms)
        assert t.loc[who, "mean_min"] == pytest.approx(x.mean())
        assert t.loc[who, "median_min"] == pytest.approx(np.median(x))
        assert t.loc[who, "sd_min"] == pytest.approx(x.std(ddof=1))
        assert t.loc[who, "seconds_per_frame"] == pytest.approx(x.sum() * 60 / (900 * len(x)))
        n = len(x)
        # scipy's (biased) skew divides by the population sd; the thesis by the sample sd.
        assert st.fisher_pearson(x) == pytest.approx(
            scipy.stats.skew(x, bias=True) * ((n - 1) / n) ** 1.5
        )
        assert st.pearson2(x) == pytest.approx(3 * (x.mean() - np.median(x)) / x.std(ddof=1))


def _three_minutes(mean: float, median: float, sd: float) -> np.ndarray:
    """Three label times (median - u, median, median + v) with the given mean, median and
    sample sd, solved by hand: v - u = 3 (mean - median); the sd gives a quadratic in u."""
    c = mean - median
    d = 3 * c
    # ((u + c)^2 + c^2 + (u + d - c)^2) / 2 = sd^2
    a2, a1, a0 = 2.0, 2 * c + 2 * (d - c), c * c + c * c + (d - c) ** 2 - 2 * sd * sd
    u = (-a1 + math.sqrt(a1 * a1 - 4 * a2 * a0)) / (2 * a2)
    return np.array([median - u, median, median + u + d])


@pytest.mark.parametrize(
    ("mean", "median", "sd", "table_3_3", "rounded"),
    # Table 3.2: labeler 1 mean 6.14, median 5.56, sd 2.62 -> Table 3.3 gives 0.658 (from
    # the rounded inputs: 0.664); labeler 2: 4.69, 5.00, 1.73 -> -0.535 (-0.538).
    [(6.14, 5.56, 2.62, 0.658, 0.6641), (4.69, 5.00, 1.73, -0.535, -0.5376)],
)
def test_pearson2_reproduces_thesis_table_3_3_from_table_3_2(mean, median, sd, table_3_3, rounded):
    x = _three_minutes(mean, median, sd)
    assert (x.mean(), np.median(x), x.std(ddof=1)) == pytest.approx((mean, median, sd))
    assert st.pearson2(x) == pytest.approx(rounded, abs=1e-3)
    assert st.pearson2(x) == pytest.approx(table_3_3, abs=0.01)


def test_issue_tables(tmp_path):
    f, _ = _schema(tmp_path)
    data = st.by_annotator(st.load_rows([f]))
    freq = st.issue_table(data).set_index("annotator")
    assert freq.loc["l1", "Glare"] == pytest.approx(40.0)
    assert freq.loc["l1", "No Issues"] == pytest.approx(40.0)
    assert freq.loc["l2", "Short path"] == pytest.approx(25.0)
    times = st.issue_time_table(data).set_index("group")
    assert times.loc["No Issues", "l1"] == pytest.approx((3.0 + 9.5) / 2)
    assert times.loc["Has Glare", "l1"] == pytest.approx((5.5 + 6.0) / 2)
    assert math.isnan(times.loc["Has Curves", "l2"])  # never reported: NA


def test_stats_command_writes_report(tmp_path, capsys):
    f, _ = _schema(tmp_path)
    rep = tmp_path / "rep"
    assert main(["stats", str(f), "-o", str(rep)]) == 0
    out = capsys.readouterr().out
    assert "Table 3.2" in out and "NA" in out and "#" in out
    assert {p.name for p in rep.iterdir()} >= {
        "time.csv",
        "skewness.csv",
        "issues.csv",
        "issue_time.csv",
        "hist_l1.png",
        "hist_l2.png",
    }
    assert main(["stats", str(tmp_path / "none.csv")]) == 2


# --------------------------------------------------------------------------- export & overlay


@pytest.fixture
def dataset(tmp_path):
    from conftest import noise_frames, write_video

    vids = tmp_path / "videos"
    vids.mkdir()
    for name in ("walk1", "walk2"):
        write_video(vids / f"{name}.mp4", noise_frames(12))
        lab = Labels()
        for f in (0, 3, 7):
            lab.set(f, FrameLabel.single([[160.0 + f, 239], [150, 150], [140, 90]]))
        write_labels(vids / f"{name}.ann.labels.csv", lab)
    return vids


def _check_export(out, vids):
    manifest = (out / "manifest.csv").read_text().splitlines()
    assert manifest[0] == "video,frame,image,mask,mask_area" and len(manifest) == 1 + 6
    shape = PathShape.for_size((320, 240))
    for row in manifest[1:]:
        video, frame, image, mask, area = row.split(",")
        m = Image.open(out / mask)
        assert m.mode == "1"  # bilevel PNG
        mm = cv2.imread(str(out / mask), cv2.IMREAD_GRAYSCALE)
        assert set(np.unique(mm)) <= {0, 255}
        expect = rasterize([np.array([[160.0 + int(frame), 239], [150, 150], [140, 90]])], shape)
        assert np.array_equal(mm, expect) and int(area) == (expect > 0).sum()
        img = cv2.imread(str(out / image))
        src = cv2.VideoCapture(str(vids / f"{video}.mp4"))
        for _ in range(int(frame) + 1):
            ok, ref = src.read()
        assert img.shape == ref.shape and np.abs(img.astype(int) - ref).mean() < 3


def test_export_masks_equal_rasterised_polygons_and_resume(dataset, tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["export", str(dataset), str(dataset), "-o", str(out), "--workers", "2"]) == 0
    _check_export(out, dataset)
    stamp = {p: p.stat().st_mtime_ns for p in out.rglob("*.png")}
    assert main(["export", str(dataset), str(dataset), "-o", str(out)]) == 0  # resumable
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*.png")} == stamp
    (out / "masks" / "walk1" / "000003.png").unlink()
    assert main(["export", str(dataset), str(dataset), "-o", str(out), "--workers", "1"]) == 0
    _check_export(out, dataset)


def test_export_every_n_takes_the_labeled_frames_numbered_a_multiple_of_n(
    dataset, tmp_path, capsys
):
    """--every 3 of frames 0, 3, 7 (two videos): 0 and 3 of each, in every image format the
    same frames (the images, the masks, the manifest, COCO's images, YOLO's label files);
    cvat, the tracks whole, refuses it in one line."""
    out = tmp_path / "ds"
    assert main(["export", str(dataset), str(dataset), "-o", str(out), "--every", "3"]) == 0
    assert "exported 4 frames of 2 video(s)" in capsys.readouterr().out
    rows = (out / "manifest.csv").read_text().splitlines()[1:]
    assert sorted((r.split(",")[0], int(r.split(",")[1])) for r in rows) == [
        ("walk1", 0), ("walk1", 3), ("walk2", 0), ("walk2", 3)
    ]  # fmt: skip
    assert sorted(p.name for p in (out / "images" / "walk1").iterdir()) == [
        "000000.jpg", "000003.jpg"
    ]  # fmt: skip
    assert sorted(p.name for p in (out / "masks" / "walk2").iterdir()) == [
        "000000.png", "000003.png"
    ]  # fmt: skip
    coco = tmp_path / "coco"
    assert main(["export", str(dataset), str(dataset), "-o", str(coco), "--format", "coco",
                 "--every", "3"]) == 0  # fmt: skip
    images = json.loads((coco / "annotations.json").read_text())["images"]
    assert sorted((i["video"], i["frame"]) for i in images) == sorted(
        (r.split(",")[0], int(r.split(",")[1])) for r in rows
    )
    yolo = tmp_path / "yolo"
    assert main(["export", str(dataset), str(dataset), "-o", str(yolo), "--format", "yolo",
                 "--every", "3"]) == 0  # fmt: skip
    assert sorted(p.name for p in (yolo / "labels" / "walk1").iterdir()) == [
        "000000.txt", "000003.txt"
    ]  # fmt: skip
    capsys.readouterr()
    assert main(["export", str(dataset), str(dataset), "-o", str(tmp_path / "cv"),
                 "--format", "cvat", "--every", "3"]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert "--every 3 is for the image formats" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "cv").exists()
    assert main(["export", str(dataset), str(dataset), "-o", str(out), "--every", "0"]) == 2
    assert "--every" in capsys.readouterr().err


def test_export_on_a_local_dask_cluster(dataset, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    from tuilabel.tools.export import plan, run_export

    out = tmp_path / "ds"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run_export(plan(dataset, dataset, out, None, "png"), scheduler=cluster.scheduler_address)
    _check_export(out, dataset)


def test_export_needs_one_annotator(dataset, tmp_path, capsys):
    write_labels(
        dataset / "walk1.bob.labels.csv", Labels({0: FrameLabel.single([[100.0, 200], [110, 120]])})
    )
    assert main(["export", str(dataset), str(dataset), "-o", str(tmp_path / "x")]) == 2
    assert "choose one annotator with --annotator" in capsys.readouterr().err
    assert (
        main(
            [
                "export",
                str(dataset),
                str(dataset),
                "-o",
                str(tmp_path / "x"),
                "--annotator",
                "bob",
                "--workers",
                "1",
            ]
        )
        == 0
    )


def test_overlay_frames_and_video(dataset, tmp_path, capsys):
    from tuilabel.core.frames import open_frames

    v, a = dataset / "walk1.mp4", dataset / "walk1.ann.labels.csv"
    frames = tmp_path / "ov"
    assert main(["overlay", str(v), str(a), str(a), "--frames", str(frames)]) == 0
    assert len(list(frames.glob("*.png"))) == 12
    img = cv2.imread(str(frames / "000003.png"))
    mask = (
        rasterize([np.array([[163.0, 239], [150, 150], [140, 90]])], PathShape.for_size((320, 240)))
        > 0
    )
    # A and B identical: the polygon is all overlap colour (magenta-ish: blue and red high).
    inside = img[mask & (np.arange(240)[:, None] > 200)].mean(0)
    assert inside[0] > 90 and inside[2] > 90
    out = tmp_path / "ov.mp4"
    assert main(["overlay", str(v), str(a), "-o", str(out)]) == 0
    assert open_frames(out).info.frame_count == 12
    assert main(["overlay", str(v), str(a)]) == 2


def test_general_route_equals_shapely_on_folding_lines_near_the_edges():
    from tuilabel.core.agreement import _general_areas

    rng = np.random.default_rng(3)
    widths = np.array([100.0, 300.0, 600.0])
    for _ in range(60):
        k = int(rng.integers(3, 9))
        a = np.column_stack([rng.uniform(-100, 1380, k), rng.uniform(100, 720, k)])
        b = np.column_stack([rng.uniform(0, 1280, k), rng.uniform(100, 720, k)])
        got = _general_areas([a], [b, a[::-1] + 15], widths, (1280, 720), 150)
        for j, w in enumerate(widths):
            ref = shapely_areas([a], [b, a[::-1] + 15], PathShape((1280, 720), 150, w))
            assert np.allclose([g[j] for g in got], ref, atol=1e-6)


# --------------------------------------------------------------------------- several paths


def _fork(x0=640.0, spread=260.0):
    """Two paths from one stem: a fork, as the two annotators of a branching trail see it."""
    stem = np.array([[x0, 719.0], [x0 - 10, 520.0]])
    left = np.vstack([stem, [[x0 - spread, 300.0], [x0 - spread - 60, 200.0]]])
    right = np.vstack([stem, [[x0 + spread, 320.0], [x0 + spread + 40, 210.0]]])
    return [left, right]


def _frame(lines) -> FrameLabel:
    return FrameLabel(tuple(PathLabel.from_xy(p) for p in lines))


def test_two_path_frames_score_their_union_exactly_against_shapely():
    rng = np.random.default_rng(7)
    frames = []
    for _ in range(40):
        a = _fork(rng.uniform(400, 900), rng.uniform(80, 400))
        b = [p + rng.normal(0, 25, p.shape) for p in _fork(rng.uniform(400, 900))]
        frames.append((a, b[::-1] if rng.random() < 0.5 else b))
    widths = [150.0, 300.0, 500.0]
    res = frame_areas(frames, widths, (1280, 720), 150)
    for i, (a, b) in enumerate(frames):
        for j, w in enumerate(widths):
            ra, rb, ri = shapely_areas(a, b, PathShape((1280, 720), 150, w))
            assert res.area_a[i, j] == pytest.approx(ra, abs=1e-6)
            assert res.area_b[i, j] == pytest.approx(rb, abs=1e-6)
            assert res.inter[i, j] == pytest.approx(ri, abs=1e-6)


def test_paths_are_paired_by_the_overlap_of_their_polygons():
    from tuilabel.core.agreement import PathMatch, match_paths

    shape = PathShape((1280, 720), 150, 300.0)
    a = _fork()
    far = np.array([[80.0, 719.0], [60.0, 400.0]])  # only B saw a trail at the left edge
    b = [a[1] + [12, 0], far, a[0] + [-20, 5]]  # in another order
    got = match_paths(a, b, shape)

    def iou_by_integration(p, q):  # the exact integrator, not polygons
        r = frame_areas([([p], [q])], [300.0], (1280, 720), 150)
        return float(r.inter[0, 0] / (r.area_a[0, 0] + r.area_b[0, 0] - r.inter[0, 0]))

    assert [(m.a, m.b) for m in got] == [(0, 2), (1, 0), (None, 1)]
    assert got[0].iou == pytest.approx(iou_by_integration(a[0], b[2]), abs=1e-9)
    assert got[1].iou == pytest.approx(iou_by_integration(a[1], b[0]), abs=1e-9)
    assert got[2] == PathMatch(None, 1, 0.0)
    # The pairing is the best in total, not the first good one: the stem is shared, so
    # A's left path overlaps B's right one too, but less.
    assert iou_by_integration(a[0], b[0]) > 0
    assert match_paths([], b, shape) == [PathMatch(None, j, 0.0) for j in range(3)]


def test_agree_and_sweep_per_path_on_two_path_files(tmp_path, capsys):
    la, lb = Labels(), Labels()
    for f in range(4):
        a = _fork(640.0 + 5 * f)
        la.set(f, _frame(a))
        lb.set(f, _frame([p + [15, 0] for p in a[::-1]]))  # B drew them the other way round
    lb.set(4, _frame(_fork()[:1]))  # A left frame 4 unlabeled
    fa, fb = tmp_path / "walk.ann.labels.csv", tmp_path / "walk.bob.labels.csv"
    write_labels(fa, la)
    write_labels(fb, lb)
    pf = tmp_path / "pf.csv"
    assert main(["agree", str(fa), str(fb), "--per-path", "--per-frame", str(pf)]) == 0
    out = capsys.readouterr().out
    rows = (tmp_path / "pf.paths.csv").read_text().splitlines()
    assert rows[0] == "video,frame,path_a,path_b,iou"
    assert rows[1].startswith("walk,0,0,1,") and rows[2].startswith("walk,0,1,0,")
    assert rows[-1] == "walk,4,,0,0.000000"
    shape = PathShape((1280, 720), 150, 300.0)
    ious = [float(r.split(",")[4]) for r in rows[1:-1]]
    for r, v in zip(rows[1:-1], ious, strict=True):
        f, i, j = (int(x) for x in r.split(",")[1:4])
        ra, rb, ri = shapely_areas([la[f].paths[i].xy], [lb[f].paths[j].xy], shape)
        assert v == pytest.approx(ri / (ra + rb - ri), abs=1e-6)
    assert (
        f"per path: mean IoU {np.mean(ious):.4f} over 8 paired path(s); unpaired: 0 of "
        "A's, 1 of B's" in out
    )
    table = tmp_path / "s.csv"
    assert (
        main(["sweep", str(fa), str(fb), "--widths", "100:500:100", "--per-path", "-o", str(table)])
        == 0
    )
    lines = table.read_text().splitlines()
    assert lines[0] == "width,iou,path_iou" and len(lines) == 6
    xs, ys = read_table(table)  # the knee reads it still
    assert list(xs) == [100, 200, 300, 400, 500]
    assert float(lines[3].split(",")[2]) == pytest.approx(np.mean(ious), abs=1e-4)


def test_export_instances_hold_each_path_index_plus_one(tmp_path, capsys):
    from conftest import noise_frames, write_video

    vids = tmp_path / "videos"
    vids.mkdir()
    write_video(vids / "fork.mp4", noise_frames(6))
    left = np.array([[160.0, 239], [150, 160], [90, 100]])
    right = np.array([[160.0, 239], [170, 160], [240, 105]])
    lab = Labels()
    lab.set(1, _frame([left, right]))
    lab.set(4, _frame([right]))
    write_labels(vids / "fork.ann.labels.csv", lab)
    out = tmp_path / "ds"
    assert main(["export", str(vids), str(vids), "-o", str(out), "--instances"]) == 0
    rows = (out / "manifest.csv").read_text().splitlines()
    assert rows[0] == "video,frame,image,mask,mask_area,instances" and len(rows) == 3
    shape = PathShape.for_size((320, 240))
    for row, lines in zip(rows[1:], ([left, right], [right]), strict=True):
        _, _, _, mask, area, inst = row.split(",")
        got = np.array(Image.open(out / inst))
        assert got.dtype == np.uint8
        union = cv2.imread(str(out / mask), cv2.IMREAD_GRAYSCALE) > 0
        # Each path rasterised on its own; where they overlap the lower index is kept.
        expect = np.zeros_like(got)
        for idx in range(len(lines) - 1, -1, -1):
            expect[rasterize([lines[idx]], shape) > 0] = idx + 1
        assert np.array_equal(got, expect)
        assert np.array_equal(got > 0, union) and int(area) == union.sum()
    assert set(np.unique(np.array(Image.open(out / rows[1].split(",")[5])))) == {0, 1, 2}
    assert (
        main(
            [
                "export",
                str(vids),
                str(vids),
                "-o",
                str(tmp_path / "c"),
                "--instances",
                "--format",
                "coco",
            ]
        )
        == 2
    )
    assert "--instances is for --format masks" in capsys.readouterr().err


def test_export_draws_each_path_at_its_own_width_unless_width_is_given(tmp_path):
    from conftest import noise_frames, write_video

    vids = tmp_path / "videos"
    vids.mkdir()
    write_video(vids / "fork.mp4", noise_frames(3, size_wh=(320, 240)))
    left = np.array([[100.0, 239], [90, 120]])
    right = np.array([[220.0, 239], [240, 120]])
    lab = Labels({0: FrameLabel((PathLabel.from_xy(left), PathLabel.from_xy(right, width=40)))})
    write_labels(vids / "fork.ann.labels.csv", lab)
    shape = PathShape.for_size((320, 240))
    for extra, right_width in (([], 40.0), (["--width", "90"], 90.0)):
        out = tmp_path / f"ds{len(extra)}"
        assert main(["export", str(vids), str(vids), "-o", str(out), "--instances", *extra]) == 0
        inst = np.array(Image.open(out / "instances" / "fork" / "000000.png"))
        left_shape = shape if not extra else PathShape((320, 240), shape.horizon, 90.0)
        right_shape = PathShape((320, 240), shape.horizon, right_width)
        assert np.array_equal(inst == 1, rasterize([left], left_shape) > 0)
        assert np.array_equal(inst == 2, (rasterize([right], right_shape) > 0) & (inst != 1))


def test_keys_per_frame_beside_seconds_per_frame(tmp_path, capsys):
    """Keys per frame pool the videos whose rows counted keys (a row from before the
    column is left out of it, not read as zero); none counted: NA."""
    f = tmp_path / "schema.csv"
    write_schema(
        f,
        [
            SchemaRow("ann", "a.mp4", 900, 900, 20, 300.0, keys=450),
            SchemaRow("ann", "b.mp4", 300, 300, 5, 100.0, keys=30),
            SchemaRow("ann", "c.mp4", 600, 600, 9, 200.0),  # written before the column
            SchemaRow("bob", "a.mp4", 900, 900, 20, 300.0),
        ],
    )
    t = st.time_table(st.by_annotator(st.load_rows([f]))).set_index("annotator")
    assert t.loc["ann", "keys_per_frame"] == pytest.approx(480 / 1200)
    assert t.loc["ann", "seconds_per_frame"] == pytest.approx(600 / 1800)
    assert np.isnan(t.loc["bob", "keys_per_frame"])
    assert main(["stats", str(f)]) == 0
    out = capsys.readouterr().out
    assert "keys_per_frame" in out and "0.40" in out


def test_seconds_and_keys_per_frame_count_the_frames_labeled(tmp_path):
    """A video labeled half way (150 of its 300 frames in 60 s, 30 keys) costs 0.4 s and
    0.2 keys a frame labeled, not 0.2 s and 0.1 keys over frames nobody labeled; with a
    video labeled to the end (600 frames, 120 s, 60 keys): 180 s / 750 frames."""
    f = tmp_path / "schema.csv"
    write_schema(f, [SchemaRow("ann", "a.mp4", 300, 150, 4, 60.0, keys=30)])
    t = st.time_table(st.by_annotator(st.load_rows([f]))).set_index("annotator")
    assert t.loc["ann", "seconds_per_frame"] == pytest.approx(0.4)
    assert t.loc["ann", "keys_per_frame"] == pytest.approx(0.2)
    write_schema(
        f,
        [
            SchemaRow("ann", "a.mp4", 300, 150, 4, 60.0, keys=30),
            SchemaRow("ann", "b.mp4", 600, 600, 9, 120.0, keys=60),
        ],
    )
    t = st.time_table(st.by_annotator(st.load_rows([f]))).set_index("annotator")
    assert t.loc["ann", "seconds_per_frame"] == pytest.approx(180 / 750)
    assert t.loc["ann", "keys_per_frame"] == pytest.approx(90 / 750)


def test_stats_progress_counts_the_videos_done_and_the_frames_labeled_by_hand(tmp_path, capsys):
    """A team's progress: ann has a.mp4 labeled to the end (900 of 900), c.mp4 a third (200
    of 600): 1 of 2 videos to the end, 1100 of 1500 frames, 73.33 %; bob one video half
    way (150 of 300): 0 to the end, 50 %. In the report's first table, and -o's
    progress.csv."""
    f = tmp_path / "schema.csv"
    write_schema(
        f,
        [
            SchemaRow("ann", "a.mp4", 900, 900, 20, 300.0),
            SchemaRow("ann", "c.mp4", 600, 200, 5, 60.0),
            SchemaRow("bob", "a.mp4", 300, 150, 5, 60.0),
        ],
    )
    t = st.progress_table(st.by_annotator(st.load_rows([f]))).set_index("annotator")
    assert t.loc["ann"].tolist() == pytest.approx([2, 1, 1100, 1500, 1100 / 15])
    assert t.loc["bob"].tolist() == pytest.approx([1, 0, 150, 300, 50.0])
    assert main(["stats", str(f), "-o", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Progress: videos labeled to the end, frames labeled of their frames")
    assert "ann       2           1            1100    1500        73.33" in out
    back = pd.read_csv(tmp_path / "rep" / "progress.csv").set_index("annotator")
    assert back.loc["bob", "labeled_pct"] == pytest.approx(50.0)


def test_stats_leaves_out_rows_of_videos_opened_and_left(tmp_path, capsys):
    """A row with no labeled frame, issue or note (older labelers wrote one for a video
    opened and left) is not a video labeled in 0.1 min: left out, and said so; a row with
    an issue and no label (a dead end) stays. Only such rows: one line, exit 2."""
    f = tmp_path / "schema.csv"
    write_schema(
        f,
        [
            SchemaRow("ann", "a.mp4", 900, 900, 20, 300.0, keys=450),
            SchemaRow("ann", "b.mp4", 300, 0, 0, 6.0, keys=1),  # opened and left
            SchemaRow("ann", "c.mp4", 600, 0, 0, 60.0, issues=("dead_end",), keys=9),
        ],
    )
    assert main(["stats", str(f)]) == 0
    out = capsys.readouterr().out
    assert "left out 1 row(s) of videos opened and left" in out
    time_table = out.split("(Table 3.2)")[1]
    (line,) = [x for x in time_table.splitlines() if x.split()[:1] == ["ann"]][:1]
    assert line.split()[1] == "2" and float(line.split()[2]) == pytest.approx(3.0)  # mean min
    write_schema(f, [SchemaRow("ann", "b.mp4", 300, 0, 0, 6.0, keys=1)])
    assert main(["stats", str(f)]) == 2
    err = capsys.readouterr().err
    assert "no row with a labeled frame, an issue or a note (1 of videos opened and left)" in err
    assert len(err.strip().splitlines()) == 1


def test_stats_of_a_folder_reads_every_schema_in_its_tree(tmp_path, capsys):
    """A project kept in dated folders has a schema.csv in each: ``stats FOLDER`` reads them
    all, the same figures as the files named one by one; a folder with none is one line."""
    for day, secs in (("2026-06-01", 300.0), ("2026-06-02/card", 420.0)):
        (tmp_path / day).mkdir(parents=True)
        write_schema(
            tmp_path / day / "schema.csv",
            [SchemaRow("ann", "GX010001.mp4", 900, 900, 20, secs, keys=450)],
        )
    assert main(["stats", str(tmp_path)]) == 0
    whole = capsys.readouterr().out
    files = [str(tmp_path / d / "schema.csv") for d in ("2026-06-01", "2026-06-02/card")]
    assert main(["stats", *files]) == 0
    assert capsys.readouterr().out == whole
    time_table = whole.split("(Table 3.2)")[1]
    (line,) = [x for x in time_table.splitlines() if x.split()[:1] == ["ann"]][:1]
    assert line.split()[1] == "2" and float(line.split()[2]) == pytest.approx(6.0)  # mean min
    (tmp_path / "empty").mkdir()
    assert main(["stats", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("empty: no schema.csv in this folder or its subfolders")
    assert len(err.splitlines()) == 1


@pytest.mark.parametrize("times", [[0.03], [2.0, 2.0], [0.5, 1.7, 3.2]])
def test_label_time_histogram_counts_every_video_and_shows_no_negative_minutes(times):
    """One annotator with one video of 0.03 min (numpy alone bins -0.47 to 0.53), two of the
    same time, or spread out: every video counted once, no bin below 0 min."""
    text = st.ascii_histogram(np.array(times))
    rows = text.splitlines()
    assert len(rows) == 10
    lows = [float(r.split("-")[0]) for r in rows]
    assert min(lows) >= 0.0
    assert sum(int(r.rsplit(" ", 1)[1]) for r in rows) == len(times)
    assert lows == sorted(lows)
