"""Dataset export: every labeled frame as an image and its path, in one of four formats.

``masks`` (the thesis's figure 2.12, one folder per video)::

    DATASET/
      images/VIDEO/000123.jpg     the frame, as decoded while labeling
      masks/VIDEO/000123.png      1-bit PNG: 255 inside the path polygon, 0 outside
      manifest.csv                video,frame,image,mask,mask_area  (paths relative)

and with ``--instances`` a second mask per frame, and a sixth manifest column::

      instances/VIDEO/000123.png  8-bit PNG: each path's index + 1 inside its polygon, 0
                                  outside (where two paths overlap, the lower index)
      manifest.csv                ...,instances

``coco``: the images, and ``annotations.json`` (COCO instances, a path's mask as RLE);
``yolo``: the images, ``labels/VIDEO/000123.txt`` (Ultralytics segmentation) and
``data.yaml``; ``cvat``: ``annotations/VIDEO.xml`` (CVAT for video 1.1 polyline tracks of
the labels themselves; no images). See :mod:`tuilabel.tools.formats`.

``--every N`` keeps the frames numbered a multiple of N; ``--val`` holds whole videos out
for validation (a ``split`` manifest column, ``annotations_train.json`` / ``_val.json``,
data.yaml's ``train`` / ``val`` folders).

Every file is written to a temporary name and renamed, so an existing file is complete: a
second run skips them (resumable, idempotent). Videos are exported in parallel by a process
pool, or by a Dask cluster (``--scheduler``).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from ..core.errors import TuilabelError
from ..core.frames import open_frames, videos_under
from ..core.geometry import PathShape
from ..core.labels import atomic_write_text
from ..core.store import load_labels
from ..core.values import show
from . import formats
from .pairs import annotator_of, keyed_label_files, label_files, video_key

MANIFEST_COLUMNS = ("video", "frame", "image", "mask", "mask_area")
INSTANCES_COLUMN = "instances"
SPLIT_COLUMN = "split"
FORMATS = ("masks", "coco", "yolo", "cvat")


@dataclass(frozen=True)
class Job:
    video: str
    labels: str
    out: str
    width: float | None
    image_format: str
    fmt: str = "masks"
    instances: bool = False
    every: int = 1  # only frames whose number is a multiple of this
    split: str = ""  # "train" or "val" where --val splits the videos; "" where it does not
    #: The video's name in the dataset: its stem, or its path below the folder of videos
    #: without the suffix (``2026-06-01/GX010001``); "" for its stem.
    key: str = ""

    @property
    def name(self) -> str:
        return self.key or Path(self.video).stem


def plan(
    videos: Path,
    labels: Path,
    out: Path,
    width: float | None,
    image_format: str,
    annotator: str | None = None,
    fmt: str = "masks",
    instances: bool = False,
    every: int = 1,
    val: tuple[str, ...] = (),
) -> list[Job]:
    """One job per (video, label file); ``every``: only the labeled frames whose number is a
    multiple of it (the same frames for every annotator and format, and on a resumed run);
    ``val``: the videos (by name, without the suffix) held out for validation, the others
    for training (whole videos: neighbouring frames are near copies)."""
    jobs = _plan(videos, labels, out, width, image_format, annotator, fmt, instances, every)
    if not val:
        return jobs
    if fmt == "cvat":
        raise TuilabelError(
            "--val is for the image formats; --format cvat exports one file a video already"
        )
    keys = [j.name for j in jobs]
    unknown = [v for v in val if v not in keys]
    if unknown:
        raise TuilabelError(
            f"--val {unknown[0]}: no such video in the export (its videos: {', '.join(keys)})"
        )
    if set(keys) <= set(val):
        raise TuilabelError(
            f"--val {','.join(val)}: every video of the export; leave one to train on"
        )
    return [
        replace(j, split="val" if k in val else "train") for j, k in zip(jobs, keys, strict=True)
    ]


def _plan(
    videos: Path,
    labels: Path,
    out: Path,
    width: float | None,
    image_format: str,
    annotator: str | None,
    fmt: str,
    instances: bool,
    every: int,
) -> list[Job]:
    if fmt not in FORMATS:
        raise TuilabelError(f"--format {show(fmt)}: expected one of {', '.join(FORMATS)}")
    if every != 1 and fmt == "cvat":
        raise TuilabelError(
            f"--every {every} is for the image formats; --format cvat exports the labels' "
            "tracks whole (no images), for CVAT to edit"
        )
    if instances and fmt != "masks":
        raise TuilabelError(
            f"--instances is for --format masks; --format {fmt} already keeps each path "
            "apart" + ("" if fmt != "cvat" else " (one track per path)")
        )
    videos, labels = Path(videos), Path(labels)
    if not videos.exists():
        raise TuilabelError(f"{videos}: no such video or folder")
    if not labels.exists():
        raise TuilabelError(f"{labels}: no such label file or folder")
    if videos.is_file():
        if labels.is_dir():
            cands = [f for f in label_files(labels) if video_key(f) == videos.stem]
            labels = _pick(videos.stem, cands, annotator, labels)
        return [Job(str(videos), str(labels), str(out), width, image_format, fmt, instances, every)]
    if labels.is_file():
        raise TuilabelError(f"{labels} is one label file: give one video, not the folder {videos}")
    by_key: dict[str, list[Path]] = {}
    for k, f in keyed_label_files(labels):
        by_key.setdefault(k, []).append(f)
    jobs = []
    named: dict[str, Path] = {}
    tree = videos_under(videos)
    stems = Counter(v.stem for v in tree)
    flat = {k for k in by_key if "/" not in k}  # label files at LABELS' top, by stem
    used: set[str] = set()
    for v in tree:  # a tree of videos, its label files in the same tree
        key = (v.relative_to(videos).parent / v.stem).as_posix()
        found = key
        if key not in by_key and v.stem in flat and stems[v.stem] == 1:
            # The tree's label files all in one folder (each of its folders labeled by
            # itself with one --out DIR): the file of the one video of that name. A name
            # that two of the tree's videos share is said below.
            found = v.stem
        cands = by_key.get(found, [])
        if annotator is not None:  # a folder: videos this annotator did not label are skipped
            cands = [c for c in cands if annotator_of(c) == annotator]
        if not cands:
            continue
        used.add(found)
        if key in named:  # walk.mov beside walk.mp4: one label file, one images folder
            raise TuilabelError(
                f"{v}: {named[key].name} beside it is another video of the same name; both "
                f"would take the label file {cands[0].name} and the dataset's folder {key}/"
            )
        named[key] = v
        f = _pick(key, cands, annotator, labels)
        jobs.append(
            Job(str(v), str(f), str(out), width, image_format, fmt, instances, every, key=key)
        )
    for k in sorted(flat - used):
        mine = [c for c in by_key[k] if annotator is None or annotator_of(c) == annotator]
        if stems[k] > 1 and mine:
            twins = [v.relative_to(videos).as_posix() for v in tree if v.stem == k]
            raise TuilabelError(
                f"{mine[0]}: {len(twins)} videos are named {k} ({', '.join(twins)}); put "
                "the label file in the subfolder of LABELS that its video is in below VIDEOS"
            )
    if not jobs:
        raise TuilabelError(f"{labels}: no label file matches a video in {videos}")
    return jobs


def _pick(key: str, cands: list[Path], annotator: str | None, where: Path) -> Path:
    if annotator is not None:
        cands = [c for c in cands if annotator_of(c) == annotator]
    if not cands:
        raise TuilabelError(
            f"{where}: no label file for video {key!r}" + (f" by {annotator}" if annotator else "")
        )
    if len(cands) > 1:
        names = ", ".join(c.name for c in cands)
        raise TuilabelError(
            f"{where}: several label files for video {key!r} ({names}); "
            "choose one annotator with --annotator"
        )
    return cands[0]


def _write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    write(tmp)
    os.replace(tmp, path)


@dataclass
class VideoExport:
    """What one video's export made: manifest rows, and what the format gathers whole."""

    rows: list[tuple] = field(default_factory=list)
    coco: list[tuple[dict, list[dict]]] = field(default_factory=list)  # (image, annotations)
    cvat: tuple[str, str] | None = None  # (video key, XML)


def export_video(job: Job) -> VideoExport:
    """Export one video's labeled frames. Skips files that are complete (resumable)."""
    out = Path(job.out)
    key = job.name
    img_dir, mask_dir, txt_dir = out / "images" / key, out / "masks" / key, out / "labels" / key
    inst_dir = out / "instances" / key
    result = VideoExport()
    with open_frames(job.video) as src:
        size = src.info.size_wh
        labels, _ = load_labels(job.labels, size)  # with a labeler's journaled edits
        past = [f for f in labels.frames if f >= src.info.frame_count]
        if past:  # checked before anything is made: a refused export leaves no folders
            raise TuilabelError(
                f"{job.labels}: frame {min(past)} is past the end of {job.video} "
                f"({src.info.frame_count} frames)"
            )
        shape = PathShape.for_size(size, max_width=job.width)
        own = job.width is None  # no --width: each path at its own width, where it has one
        if job.fmt == "cvat":  # the labels themselves: no frame is decoded
            result.cvat = (key, formats.cvat_video_xml(labels, key, src.info.frame_count, size))
            return result
        img_dir.mkdir(parents=True, exist_ok=True)
        if job.fmt == "masks":
            mask_dir.mkdir(parents=True, exist_ok=True)
            if job.instances:
                inst_dir.mkdir(parents=True, exist_ok=True)
        if job.fmt == "yolo":
            txt_dir.mkdir(parents=True, exist_ok=True)
        for f in sorted(f for f in labels.frames if f % job.every == 0):
            img_path = img_dir / f"{f:06d}.{job.image_format}"
            if not img_path.exists():
                frame = src.read(f)
                params = [cv2.IMWRITE_JPEG_QUALITY, 95] if job.image_format == "jpg" else []
                _write_atomic(img_path, lambda p, fr=frame, prm=params: _imwrite(p, fr, prm))
            image = str(img_path.relative_to(out))
            if job.fmt == "coco":
                info = {"file_name": image, "width": size[0], "height": size[1]}
                info.update(video=key, frame=f)
                result.coco.append((info, formats.coco_annotations(labels[f], shape, own)))
                continue
            if job.fmt == "yolo":
                txt = txt_dir / f"{f:06d}.txt"
                if not txt.exists():
                    lines = formats.yolo_lines(labels[f], shape, own_widths=own)
                    text = "".join(ln + "\n" for ln in lines)
                    _write_atomic(txt, lambda p, t=text: p.write_text(t))
                continue
            mask_path = mask_dir / f"{f:06d}.png"
            masks = formats.path_masks(labels[f], shape, own)
            mask = np.logical_or.reduce(masks) if masks else np.zeros(size[::-1], bool)
            if not mask_path.exists():
                _write_atomic(mask_path, lambda p, m=mask: Image.fromarray(m).save(p, "PNG"))
            row = (key, f, image, str(mask_path.relative_to(out)), int(mask.sum()))
            if job.instances:
                inst_path = inst_dir / f"{f:06d}.png"
                if not inst_path.exists():
                    inst = instance_mask(labels[f], shape, own)
                    _write_atomic(inst_path, lambda p, m=inst: Image.fromarray(m).save(p, "PNG"))
                row += (str(inst_path.relative_to(out)),)
            result.rows.append(row)
    return result


def instance_mask(label, shape: PathShape, own_widths: bool = True) -> np.ndarray:
    """uint8: each path's index + 1 inside its polygon, 0 outside; where paths overlap, the
    lower index (path 0 is the one a person drew first). At most 255 paths."""
    if len(label.paths) > 255:
        raise TuilabelError(f"{len(label.paths)} paths in one frame: an 8-bit mask holds 255")
    out = np.zeros(shape.size_wh[::-1], np.uint8)
    masks = formats.path_masks(label, shape, own_widths)
    for idx in range(len(masks) - 1, -1, -1):
        out[masks[idx]] = idx + 1
    return out


def _imwrite(path: Path, frame: np.ndarray, params) -> None:
    ext = ".jpg" if path.suffix == ".jpg" else ".png"
    ok, buf = cv2.imencode(ext, frame, params)
    if not ok:
        raise TuilabelError(f"{path}: could not encode the frame")
    path.write_bytes(buf.tobytes())


def stored_warnings(jobs: list[Job]) -> list[str]:
    """Of the jobs' rotated videos, label files that look written on the stored frames
    (:func:`~tuilabel.core.turn.lines_as_stored`): their masks would lie on the frames
    turned; said, the export goes on (a look at the lines, not a certainty)."""
    from ..core.avframes import display_turns
    from ..core.turn import lines_as_stored

    out = []
    for job in jobs:
        if Path(job.video).is_dir():
            continue
        turns, stored = display_turns(job.video)
        if not turns:
            continue
        labels, _ = load_labels(job.labels)
        if why := lines_as_stored(labels, Path(job.labels), Path(job.video), turns, stored):
            out.append(f"{why}; exported as it is")
    return out


def run_export(
    jobs: list[Job],
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Run the jobs and write the manifest; returns its path."""
    out = Path(jobs[0].out)
    results: list[list[tuple]] = []
    if scheduler:
        try:
            from dask.distributed import Client
            from dask.distributed import as_completed as dask_completed
        except ImportError:
            raise TuilabelError("--scheduler needs Dask: pip install 'tuilabel[dask]'") from None
        with Client(scheduler) as client:
            futures = client.map(export_video, jobs, pure=False)
            for i, fut in enumerate(dask_completed(futures), start=1):
                results.append(fut.result())
                if progress is not None:
                    progress(i, len(jobs))
    elif (workers or 0) == 1 or len(jobs) == 1:
        for i, job in enumerate(jobs, start=1):
            results.append(export_video(job))
            if progress is not None:
                progress(i, len(jobs))
    else:
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            futs = {pool.submit(export_video, j): j for j in jobs}
            for i, fut in enumerate(as_completed(futs), start=1):
                try:
                    results.append(fut.result())
                except BrokenProcessPool:  # a worker died (killed, out of memory)
                    raise TuilabelError(
                        f"{futs[fut].video}: the export worker stopped unexpectedly; "
                        "try again with --workers 1 to see why"
                    ) from None
                if progress is not None:
                    progress(i, len(jobs))
    out.mkdir(parents=True, exist_ok=True)
    fmt = jobs[0].fmt
    # --val: each video's part ("train" or "val"); empty where the videos are not split.
    split = {j.name: j.split for j in jobs if j.split}
    if fmt == "coco":
        pairs = sorted(
            (pair for part in results for pair in part.coco),
            key=lambda pr: (pr[0]["video"], pr[0]["frame"]),
        )
        for name, part in [("annotations", pairs)] + [
            (f"annotations_{s}", [p for p in pairs if split[p[0]["video"]] == s])
            for s in ("train", "val")
            if split
        ]:  # with --val, each part in a document of its own too (ids of its own)
            doc = formats.coco_document([i for i, _ in part], [a for _, a in part])
            atomic_write_text(out / f"{name}.json", json.dumps(doc, separators=(",", ":")) + "\n")
        return out / "annotations.json"
    if fmt == "yolo":
        target = out / "data.yaml"
        if split:
            folders = {
                s: sorted(f"images/{key}" for key, part in split.items() if part == s)
                for s in ("train", "val")
            }
            text = formats.yolo_data_yaml(folders["train"], folders["val"])
        else:
            text = formats.yolo_data_yaml(["images"], [])
        atomic_write_text(target, text)
        return target
    if fmt == "cvat":
        folder = out / "annotations"
        folder.mkdir(exist_ok=True)
        for part in results:
            key, xml = part.cvat
            (folder / key).parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(folder / f"{key}.xml", xml)
        return folder
    rows = sorted(r for part in results for r in part.rows)
    header = MANIFEST_COLUMNS + ((INSTANCES_COLUMN,) if jobs[0].instances else ())
    if split:  # which part each frame is in, the last column
        header += (SPLIT_COLUMN,)
        rows = [(*r, split[r[0]]) for r in rows]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    manifest = out / "manifest.csv"
    atomic_write_text(manifest, buf.getvalue())
    return manifest
