"""Export formats other tools read (COCO, YOLO segmentation, CVAT), checked by readers we did
not write (pycocotools, OpenCV's polygon fill, an XML schema of CVAT's published format), and
``tuilabel import`` of CVAT XML."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from tuilabel.core.labels import format_labels, read_labels
from tuilabel.tools.formats import coco_rle

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
DATA = Path(__file__).resolve().parent / "data"
VIDEO = SAMPLE / "trail.mp4"


def _tuilabel(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tuilabel", *map(str, args)],
        capture_output=True, text=True, timeout=300, cwd=cwd,
    )  # fmt: skip


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("exports")
    labels = SAMPLE / "trail.alice.labels.csv"
    out = {}
    for fmt in ("masks", "coco", "yolo", "cvat"):
        r = _tuilabel("export", VIDEO, labels, "-o", root / fmt, "--format", fmt)
        assert r.returncode == 0, r.stderr
        out[fmt] = root / fmt
    return out


def _mask(masks: Path, frame: int) -> np.ndarray:
    return np.array(Image.open(masks / "masks" / "trail" / f"{frame:06d}.png")) > 0


def test_rle_by_hand():
    m = np.array([[0, 1, 1], [0, 1, 0]], bool)  # column-major: 0 0 | 1 1 | 1 0
    assert coco_rle(m) == {"size": [2, 3], "counts": [2, 3, 1]}
    assert coco_rle(np.ones((2, 2), bool))["counts"] == [0, 4]  # starts with no zeros


def test_coco_export_decodes_with_pycocotools_to_our_masks(exports):
    from pycocotools import mask as mask_utils
    from pycocotools.coco import COCO

    coco = COCO(str(exports["coco"] / "annotations.json"))
    assert [c["name"] for c in coco.loadCats(coco.getCatIds())] == ["path"]
    images = coco.loadImgs(coco.getImgIds())
    assert len(images) == len(read_labels(SAMPLE / "trail.alice.labels.csv").frames)
    for img in images:
        anns = coco.loadAnns(coco.getAnnIds(imgIds=img["id"]))
        union = np.zeros((img["height"], img["width"]), bool)
        for a in anns:
            m = coco.annToMask(a).astype(bool)
            assert a["area"] == pytest.approx(float(mask_utils.area(coco.annToRLE(a))))
            if m.any():
                ys, xs = np.nonzero(m)
                assert a["bbox"] == [
                    xs.min(),
                    ys.min(),
                    xs.max() - xs.min() + 1,
                    ys.max() - ys.min() + 1,
                ]
            union |= m
        assert (union == _mask(exports["masks"], img["frame"])).all(), img["file_name"]
        assert (exports["coco"] / img["file_name"]).exists()


def test_yolo_polygons_filled_by_opencv_overlap_our_masks(exports):
    root = exports["yolo"]
    assert "names:" in (root / "data.yaml").read_text()
    files = sorted((root / "labels" / "trail").glob("*.txt"))
    assert len(files) == len(read_labels(SAMPLE / "trail.alice.labels.csv").frames)
    inter = union = 0
    for txt in files:
        frame = int(txt.stem)
        assert (root / "images" / "trail" / f"{frame:06d}.jpg").exists()
        ours = _mask(exports["masks"], frame)
        h, w = ours.shape
        theirs = np.zeros((h, w), np.uint8)
        for line in txt.read_text().splitlines():
            cls, *nums = line.split()
            assert cls == "0" and len(nums) % 2 == 0 and len(nums) >= 6
            xy = np.array(nums, float).reshape(-1, 2) * (w, h)
            assert ((xy >= 0) & (xy <= (w, h))).all()
            pts = np.round((xy - 0.5) * 256).astype(np.int32)  # pixel centres, 8-bit subpixel
            cv2.fillPoly(theirs, [pts], 1, cv2.LINE_8, 8)
        inter += int((ours & (theirs > 0)).sum())
        union += int((ours | (theirs > 0)).sum())
    assert inter / union >= 0.995


def _ultralytics_folders(yaml_file: Path) -> dict[str, list[Path]]:
    """data.yaml's train and val image folders as Ultralytics resolves them from
    ``data=yaml_file`` (check_det_dataset): with no ``path:`` key, the root is the file's
    folder (``path: .`` was its datasets_dir setting or the folder it ran in)."""
    import yaml

    data = yaml.safe_load(yaml_file.read_text())
    assert "path" not in data and data["names"] == {0: "path"}
    lists = {k: data[k] if isinstance(data[k], list) else [data[k]] for k in ("train", "val")}
    return {k: [yaml_file.parent / f for f in v] for k, v in lists.items()}


def _images_and_labels(folders: list[Path]) -> dict[Path, Path]:
    """Every image under the folders and its label file by Ultralytics' rule (img2label_paths:
    the last /images/ of the path made /labels/, the suffix .txt)."""
    out = {}
    for folder in folders:
        assert folder.is_dir(), folder
        for img in sorted(folder.rglob("*.jpg")):
            head, _, tail = str(img).rpartition("/images/")
            out[img] = Path(f"{head}/labels/{tail}").with_suffix(".txt")
    return out


def test_yolo_data_yaml_finds_every_image_and_its_labels_from_its_own_folder(exports):
    folders = _ultralytics_folders(exports["yolo"] / "data.yaml")
    assert folders["train"] == folders["val"]  # no --val: no held-out set
    pairs = _images_and_labels(folders["train"])
    assert len(pairs) == len(read_labels(SAMPLE / "trail.alice.labels.csv").frames)
    assert all(txt.is_file() for txt in pairs.values())


def test_export_val_holds_whole_videos_out_in_every_format(tmp_path):
    """--val trail of the sample's two videos: trail's frames are the validation set and
    fork's the training set, in the manifest's split column, in COCO's two extra documents
    (a partition of annotations.json's images, each with ids of its own) and in data.yaml's
    folders; a name that is no video, or every video, or cvat: one line, nothing made."""
    base = [SAMPLE, SAMPLE, "--annotator", "alice", "--val", "trail", "--every", "20"]
    r = _tuilabel("export", *base[:2], "-o", tmp_path / "m", *base[2:])
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / "m" / "manifest.csv").read_text().splitlines()
    assert rows[0] == "video,frame,image,mask,mask_area,split"
    split = {tuple(r.split(",")[:2]): r.split(",")[-1] for r in rows[1:]}
    assert {v for (video, _), v in split.items() if video == "trail"} == {"val"}
    assert {v for (video, _), v in split.items() if video == "fork"} == {"train"}
    assert len(split) == 12  # frames 0, 20, ... 100 of each

    r = _tuilabel("export", *base[:2], "-o", tmp_path / "c", "--format", "coco", *base[2:])
    assert r.returncode == 0, r.stderr
    docs = {n: json.loads((tmp_path / "c" / f"{n}.json").read_text())
            for n in ("annotations", "annotations_train", "annotations_val")}  # fmt: skip
    seen = {n: {(i["video"], i["frame"]) for i in d["images"]} for n, d in docs.items()}
    assert seen["annotations_train"] | seen["annotations_val"] == seen["annotations"]
    assert not seen["annotations_train"] & seen["annotations_val"]
    assert {v for v, _ in seen["annotations_val"]} == {"trail"}
    for d in docs.values():
        ids = {i["id"] for i in d["images"]}
        assert (
            ids == set(range(1, len(ids) + 1)) and {a["image_id"] for a in d["annotations"]} <= ids
        )
    assert sum(
        len(docs[n]["annotations"]) for n in ("annotations_train", "annotations_val")
    ) == len(docs["annotations"]["annotations"])
    from pycocotools.coco import COCO

    for part in ("annotations_train", "annotations_val"):  # each one a COCO document
        coco = COCO(str(tmp_path / "c" / f"{part}.json"))
        anns = coco.loadAnns(coco.getAnnIds())
        assert anns and all(coco.annToMask(a).sum() == a["area"] for a in anns)

    r = _tuilabel("export", *base[:2], "-o", tmp_path / "y", "--format", "yolo", *base[2:])
    assert r.returncode == 0, r.stderr
    folders = _ultralytics_folders(tmp_path / "y" / "data.yaml")
    for part, video in (("train", "fork"), ("val", "trail")):
        pairs = _images_and_labels(folders[part])
        assert {img.parent.name for img in pairs} == {video} and len(pairs) == 6
        assert all(txt.is_file() for txt in pairs.values())

    for extra, says in (
        (["--val", "nope"], "--val nope: no such video in the export (its videos: fork, trail)"),
        (["--val", "trail,fork"], "--val trail,fork: every video of the export"),
        (["--val", "trail", "--format", "cvat"], "--val is for the image formats"),
    ):
        r = _tuilabel(
            "export", SAMPLE, SAMPLE, "-o", tmp_path / "x", "--annotator", "alice", *extra
        )
        assert r.returncode == 2 and says in r.stderr and len(r.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "x").exists()


def _tree(root: Path) -> list[Path]:
    """Two days' folders each holding a trail.mp4 (a camera's names repeat from card to
    card) and its label file: alice's on the first day, bob's (as alice's) on the second."""
    days = [root / "2026-06-01", root / "2026-06-02" / "card"]
    for day, whose in zip(days, ("alice", "bob"), strict=True):
        day.mkdir(parents=True)
        shutil.copy(VIDEO, day / "trail.mp4")
        shutil.copy(SAMPLE / f"trail.{whose}.labels.csv", day / "trail.alice.labels.csv")
    return days


def test_export_of_a_tree_names_each_video_by_its_path_below_the_folder(tmp_path):
    """A project kept in dated folders exports whole: each video's frames go under its path
    below the folder (two cards' trail.mp4 are two videos, not one folder of both), the
    same images and masks as each folder exported by itself; --val names a video so; COCO's
    file names and CVAT's files follow. Two videos of one name in a folder: one line."""
    root = tmp_path / "walks"
    days = _tree(root)
    keys = ["2026-06-01/trail", "2026-06-02/card/trail"]
    r = _tuilabel("export", root, root, "-o", tmp_path / "m", "--every", "20", "--val", keys[1])
    assert r.returncode == 0, r.stderr
    rows = [ln.split(",") for ln in (tmp_path / "m" / "manifest.csv").read_text().splitlines()]
    assert sorted({(row[0], row[-1]) for row in rows[1:]}) == [(keys[0], "train"), (keys[1], "val")]
    for key, day in zip(keys, days, strict=True):
        alone = tmp_path / "alone" / key
        r = _tuilabel("export", day, day, "-o", alone, "--every", "20")
        assert r.returncode == 0, r.stderr
        for kind in ("images", "masks"):
            ours = sorted((tmp_path / "m" / kind / key).iterdir())
            ref = sorted((alone / kind / "trail").iterdir())
            assert [p.name for p in ours] == [p.name for p in ref] and len(ours) == 6
            assert all(a.read_bytes() == b.read_bytes() for a, b in zip(ours, ref, strict=True))
    first, second = (tmp_path / "m" / "masks" / k / "000100.png" for k in keys)
    assert first.read_bytes() != second.read_bytes()  # alice's and bob's lines, kept apart

    r = _tuilabel("export", root, root, "-o", tmp_path / "c", "--format", "coco", "--every", "50")
    assert r.returncode == 0, r.stderr
    from pycocotools.coco import COCO

    coco = COCO(str(tmp_path / "c" / "annotations.json"))
    names = sorted(i["file_name"] for i in coco.loadImgs(coco.getImgIds()))
    assert names == [f"images/{k}/{f:06d}.jpg" for k in keys for f in (0, 50, 100)]
    assert all((tmp_path / "c" / n).is_file() for n in names)
    r = _tuilabel("export", root, root, "-o", tmp_path / "x", "--format", "cvat")
    assert r.returncode == 0, r.stderr
    assert sorted(p.relative_to(tmp_path / "x").as_posix()
                  for p in (tmp_path / "x").rglob("*.xml")) == [
        f"annotations/{k}.xml" for k in keys]  # fmt: skip
    # Imported back into a folder: the task's last part names the file, in that folder
    # (a task named ../x, as CVAT allows, lands there too, not above it).
    xml = tmp_path / "x" / "annotations" / f"{keys[1]}.xml"
    evil = tmp_path / "evil.xml"
    evil.write_text(xml.read_text().replace(f"<name>{keys[1]}</name>", "<name>../up</name>"))
    (tmp_path / "back").mkdir()
    for f, name in ((xml, "trail"), (evil, "up")):
        r = _tuilabel("import", f, "-o", tmp_path / "back", "--annotator", "bob")
        assert r.returncode == 0, r.stderr
        got = read_labels(tmp_path / "back" / f"{name}.bob.labels.csv")
        assert got.frames == read_labels(days[1] / "trail.alice.labels.csv").frames

    shutil.copy(VIDEO, days[0] / "trail.mov")
    r = _tuilabel("export", root, root, "-o", tmp_path / "no")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "trail.mp4: trail.mov beside it is another video of the same name" in r.stderr
    assert not (tmp_path / "no").exists()


def test_export_of_a_tree_takes_its_label_files_from_one_flat_folder(tmp_path):
    """Each folder labeled by itself with one --out DIR leaves the tree's label files in
    one folder: a video of a name no other video of the tree has takes the file of its
    name there, into the dataset under its path as from the mirrored tree; a name two
    videos share (two cards' trail.mp4) is one line, not one video's labels on the other."""
    root, flat, mirror = tmp_path / "walks", tmp_path / "flat", tmp_path / "mirror"
    keys = ["2026-06-01/walk1", "2026-06-02/card/walk2"]
    flat.mkdir()
    for key, whose in zip(keys, ("alice", "bob"), strict=True):
        video = root / f"{key}.mp4"
        video.parent.mkdir(parents=True)
        shutil.copy(VIDEO, video)
        (mirror / key).parent.mkdir(parents=True, exist_ok=True)
        name = f"{video.stem}.alice.labels.csv"
        for folder in (flat, (mirror / key).parent):
            shutil.copy(SAMPLE / f"trail.{whose}.labels.csv", folder / name)
    for labels, out in ((flat, "f"), (mirror, "m")):
        r = _tuilabel("export", root, labels, "-o", tmp_path / out, "--every", "40")
        assert r.returncode == 0, r.stderr
    for key in keys:
        ours = sorted((tmp_path / "f" / "masks" / key).iterdir())
        ref = sorted((tmp_path / "m" / "masks" / key).iterdir())
        assert [p.name for p in ours] == [p.name for p in ref] and len(ours) == 3
        assert all(a.read_bytes() == b.read_bytes() for a, b in zip(ours, ref, strict=True))
    assert (tmp_path / "f" / "manifest.csv").read_bytes() == (
        tmp_path / "m" / "manifest.csv"
    ).read_bytes()

    twins = tmp_path / "twins"
    _tree(twins)
    (tmp_path / "one").mkdir()
    shutil.copy(SAMPLE / "trail.alice.labels.csv", tmp_path / "one" / "trail.alice.labels.csv")
    r = _tuilabel("export", twins, tmp_path / "one", "-o", tmp_path / "no")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert (
        "trail.alice.labels.csv: 2 videos are named trail (2026-06-01/trail.mp4, "
        "2026-06-02/card/trail.mp4)" in r.stderr
    )
    assert not (tmp_path / "no").exists()


def test_agree_over_a_tree_pairs_each_folder_s_files(tmp_path):
    """``agree ROOT ROOT --annotators`` over a project's dated folders: each video by its
    path below ROOT, with the IoU of its two files given by name."""
    root = tmp_path / "walks"
    days = _tree(root)
    for day in days:  # bob's file beside alice's in each folder
        shutil.copy(SAMPLE / "trail.bob.labels.csv", day / "trail.bob.labels.csv")
    for where in (root, days[0]):  # what macOS leaves on an exFAT disk: no label files
        (where / "._trail.bob.labels.csv").write_bytes(b"\x00\x05\x16\x07")
    r = _tuilabel("agree", root, root, "--annotators", "alice", "bob")
    assert r.returncode == 0, r.stderr
    assert "unpaired" not in r.stdout  # (the ._ files were "unpaired: .../._trail...")
    lines = [ln for ln in r.stdout.splitlines() if ": mean IoU" in ln]
    assert [ln.split(":")[0] for ln in lines] == [
        "2026-06-01/trail",
        "2026-06-02/card/trail",
        "all",
    ]
    one = _tuilabel("agree", days[0] / "trail.alice.labels.csv", days[0] / "trail.bob.labels.csv")
    assert one.returncode == 0, one.stderr
    alone = one.stdout.splitlines()[0]
    assert lines[0].split(":", 1)[1] == alone.split(":", 1)[1]
    assert "mean IoU 1.0000" in lines[1]  # bob's file against itself


def test_cvat_export_is_valid_cvat_xml_and_comes_back_identical(exports, tmp_path):
    import xmlschema

    schema = xmlschema.XMLSchema(DATA / "cvat-1.1.xsd")
    xml = exports["cvat"] / "annotations" / "trail.xml"
    schema.validate(xml)
    for hand in ("cvat-video-hand.xml", "cvat-images-hand.xml"):
        schema.validate(DATA / hand)  # the schema takes what CVAT writes ...
    broken = tmp_path / "broken.xml"  # ... and refuses what it does not
    broken.write_text(xml.read_text().replace('keyframe="1" ', "", 1))
    assert not schema.is_valid(broken)
    for who in ("alice", "bob"):
        labels = SAMPLE / f"trail.{who}.labels.csv"
        r = _tuilabel("export", VIDEO, labels, "-o", tmp_path / who, "--format", "cvat")
        assert r.returncode == 0, r.stderr
        back = tmp_path / f"{who}.labels.csv"
        xml = tmp_path / who / "annotations" / "trail.xml"
        r = _tuilabel("import", xml, "-o", back, "--video", VIDEO)
        assert r.returncode == 0, r.stderr
        assert format_labels(read_labels(back)) == format_labels(read_labels(labels))


def test_cvat_export_marks_keyframes_and_where_a_path_ends(tmp_path):
    labels = tmp_path / "trail.t.labels.csv"
    labels.write_text(
        "frame,path,point,x,y,source,pid\n"
        "3,0,0,640,719,manual,0\n3,0,1,650,500,manual,1\n"
        "4,0,0,641,719,tracked,0\n4,0,1,651,500,tracked,1\n"
    )
    r = _tuilabel("export", VIDEO, labels, "-o", tmp_path / "x", "--format", "cvat")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "x" / "annotations" / "trail.xml").read_text()
    assert '<polyline frame="3" keyframe="1" outside="0"' in text
    assert '<polyline frame="4" keyframe="0" outside="0"' in text
    assert '<polyline frame="5" keyframe="1" outside="1"' in text  # the path ends after 4


def test_import_cvat_for_video_and_for_images_written_by_hand(tmp_path):
    out = tmp_path / "v.labels.csv"
    r = _tuilabel("import", DATA / "cvat-video-hand.xml", "-o", out, "--video", VIDEO)
    assert r.returncode == 0, r.stderr
    assert "resampled 1 line(s) of more than 10 points to 10" in r.stdout
    assert "skipped shapes other than polylines: box 1" in r.stdout
    got = read_labels(out, (1280, 720))
    assert sorted(got.frames) == [0, 1]  # frame 2: the track is outside
    assert got[0].paths[0].points == ((640.0, 719.0), (650.5, 500.25), (660.0, 300.0))
    assert got[0].paths[0].source == "manual" and got[1].paths[0].source == "tracked"
    assert len(got[1].paths) == 2 and len(got[1].paths[1]) == 10
    assert got[1].paths[1].points[0] == (100.0, 719.0) and got[1].paths[1].points[-1] == (
        210.0,
        380.0,
    )
    out2 = tmp_path / "i.labels.csv"
    r = _tuilabel("import", DATA / "cvat-images-hand.xml", "-o", out2)
    assert r.returncode == 0, r.stderr
    assert "polygon 1" in r.stdout and "CVAT for images 1.1" in r.stdout
    got = read_labels(out2, (1280, 720))
    assert sorted(got.frames) == [0, 2] and len(got[2].paths) == 2


def test_import_refuses_in_one_line(tmp_path):
    bad = tmp_path / "late.xml"
    text = (DATA / "cvat-video-hand.xml").read_text()
    head = '<polyline frame="1" outside="0" occluded="0" keyframe="1"'
    bad.write_text(text.replace(head, head.replace('"1"', '"500"', 1)))
    line = next(i for i, ln in enumerate(bad.read_text().splitlines(), 1) if 'frame="500"' in ln)
    r = _tuilabel("import", bad, "-o", tmp_path / "x.csv", "--video", VIDEO)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert f"late.xml:{line}: frame 500 is outside the video (frames 0..119)" in r.stderr
    assert not (tmp_path / "x.csv").exists()
    junk = tmp_path / "junk.xml"
    junk.write_text("<annotations><track></annotations>")
    r = _tuilabel("import", junk, "-o", tmp_path / "y.csv")
    assert r.returncode == 2 and "junk.xml:1: not XML" in r.stderr
    bomb = tmp_path / "bomb.xml"
    bomb.write_text('<?xml version="1.0"?><!DOCTYPE a [<!ENTITY b "c">]><annotations/>')
    r = _tuilabel("import", bomb, "-o", tmp_path / "z.csv")
    assert r.returncode == 2 and "DOCTYPE" in r.stderr
    existing = tmp_path / "have.labels.csv"
    shutil.copy(SAMPLE / "trail.bob.labels.csv", existing)
    r = _tuilabel("import", DATA / "cvat-video-hand.xml", "-o", existing)
    assert r.returncode == 2 and "exists" in r.stderr
    assert existing.read_text() == (SAMPLE / "trail.bob.labels.csv").read_text()


def test_exports_resume_without_redoing_work(exports):
    before = {p: p.stat().st_mtime_ns for p in (exports["yolo"] / "labels").rglob("*.txt")}
    images = {p: p.stat().st_mtime_ns for p in (exports["coco"] / "images").rglob("*.jpg")}
    for fmt in ("yolo", "coco"):
        r = _tuilabel(
            "export", VIDEO, SAMPLE / "trail.alice.labels.csv", "-o", exports[fmt], "--format", fmt
        )
        assert r.returncode == 0, r.stderr
    assert {p: p.stat().st_mtime_ns for p in before} == before
    assert {p: p.stat().st_mtime_ns for p in images} == images
    assert json.loads((exports["coco"] / "annotations.json").read_text())["annotations"]


def test_datumaro_reads_the_cvat_export_as_our_labels(exports):
    """Datumaro's CVAT importer (a reader we did not write) sees every labeled frame with the
    same points, keyframe flags and attributes. (Datumaro is not in the test extras: it pins
    opencv-python-headless below 5, which would test another OpenCV than users get; where it
    is installed, this runs. The XML schema test runs everywhere.)"""
    pytest.importorskip("datumaro")
    from datumaro.components.dataset import Dataset

    labels = read_labels(SAMPLE / "trail.alice.labels.csv")
    ds = Dataset.import_from(str(exports["cvat"] / "annotations" / "trail.xml"), "cvat")
    seen = {}
    for item in ds:
        for a in item.annotations:
            seen[(item.attributes["frame"], a.attributes["track_id"])] = a
    assert sorted(f for f, _ in seen) == sorted(labels.frames)
    for (f, t), a in seen.items():
        path = labels[f].paths[t]
        # (Datumaro keeps points to 1/100 px; our file holds 1/1000)
        assert np.array(a.points).reshape(-1, 2) == pytest.approx(path.xy, abs=0.006)
        assert a.attributes["keyframe"] == (path.source in ("manual", "copied"))
        assert a.attributes["pids"] == " ".join(map(str, path.ids))


def test_datumaro_and_our_import_agree_on_a_cvat_file_written_by_hand(tmp_path):
    pytest.importorskip("datumaro")
    from datumaro.components.dataset import Dataset

    from tuilabel.tools.formats import read_cvat

    ds = Dataset.import_from(str(DATA / "cvat-video-hand.xml"), "cvat")
    theirs = {
        (item.attributes["frame"], a.attributes["track_id"]): np.array(a.points).reshape(-1, 2)
        for item in ds
        for a in item.annotations
        if a.type.name == "polyline" and not a.attributes.get("outside")
    }
    ours = read_cvat(DATA / "cvat-video-hand.xml", 120, (1280, 720)).labels
    assert sorted({f for f, _ in theirs}) == sorted(ours.frames)
    for (f, t), xy in theirs.items():
        if len(xy) <= 10:  # (we resample longer lines to ten points)
            assert ours[f].paths[t].xy == pytest.approx(xy, abs=0.006)
