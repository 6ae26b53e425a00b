"""Label formats other tools read: COCO instances, YOLO segmentation, CVAT for video 1.1.

Writers take a video's labels and the :class:`PathShape` its masks use, so every format holds
the same polygons as ``tuilabel export``'s masks:

* :func:`coco_rle` / :func:`coco_document`: COCO instances, one annotation per path, the
  path's mask as uncompressed RLE (column-major run lengths, starting with the zeros) with
  ``iscrowd`` 0 — what pycocotools' ``annToRLE``/``frPyObjects`` read;
* :func:`yolo_lines`: Ultralytics segmentation lines (class, then the polygon normalised to
  0..1), the path polygon simplified within 0.5 px;
* :func:`cvat_video_xml`: the labels themselves as CVAT for video 1.1 polyline tracks (one
  per path index), ``keyframe="1"`` on manual frames, ``outside="1"`` where a path ends,
  attributes ``source``, ``width`` and ``pids`` (so that an import gives back the same file).

:func:`read_cvat` reads CVAT for video 1.1 and CVAT for images 1.1 polylines back.
"""

from __future__ import annotations

import math
import xml.parsers.expat
from dataclasses import dataclass, field, replace
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np
from shapely.geometry import MultiPolygon, Polygon

from ..core.errors import LabelFileError
from ..core.geometry import PathShape, path_polygon, point_at_fraction, rasterize
from ..core.labels import (
    MAX_POINTS,
    SOURCES,
    FrameLabel,
    Labels,
    PathLabel,
    format_number,
    inside_frame,
    outside_text,
    read_text_file,
)
from ..core.values import show

LABEL = "path"  # the one category / label name

# --------------------------------------------------------------------------- COCO


def coco_rle(mask: np.ndarray) -> dict:
    """Uncompressed COCO RLE of a binary mask: ``{"size": [h, w], "counts": [...]}``,
    run lengths over the mask read column by column, the first run being zeros."""
    flat = (np.asarray(mask) > 0).ravel(order="F").astype(np.int8)
    change = np.flatnonzero(np.diff(flat)) + 1
    bounds = np.concatenate([[0], change, [flat.size]])
    counts = np.diff(bounds).tolist()
    if flat.size and flat[0] == 1:
        counts = [0, *counts]
    return {"size": [int(mask.shape[0]), int(mask.shape[1])], "counts": counts}


def own_shape(p, shape: PathShape, own_widths: bool = True) -> PathShape:
    """The shape path ``p`` is drawn with: at its own width where it has one (set in the
    labeler with '[' ']' on a frame of several paths) and ``own_widths``, else ``shape``'s."""
    if own_widths and p.width:
        return replace(shape, max_width=float(p.width))
    return shape


def path_masks(label: FrameLabel, shape: PathShape, own_widths: bool = True) -> list[np.ndarray]:
    """Each path's own mask (the frame's mask is their union)."""
    return [rasterize([p.xy], own_shape(p, shape, own_widths)) > 0 for p in label.paths]


def coco_annotations(label: FrameLabel, shape: PathShape, own_widths: bool = True) -> list[dict]:
    """One COCO annotation (without ids) per path of a frame."""
    out = []
    for p_idx, m in enumerate(path_masks(label, shape, own_widths)):
        if len(label.paths[p_idx]) == 0:
            continue  # a path that ended before this frame: nothing of it here
        area = int(m.sum())
        if area:
            ys, xs = np.nonzero(m)
            x0, y0 = int(xs.min()), int(ys.min())
            bbox = [x0, y0, int(xs.max()) - x0 + 1, int(ys.max()) - y0 + 1]
        else:
            bbox = [0, 0, 0, 0]
        out.append(
            {
                "category_id": 1,
                "segmentation": coco_rle(m),
                "area": area,
                "bbox": bbox,
                "iscrowd": 0,
                "path": p_idx,
                "source": label.paths[p_idx].source,
            }
        )
    return out


def coco_document(images: list[dict], per_image: list[list[dict]]) -> dict:
    """The COCO instances document: ``images`` (with ids given here), their annotations."""
    doc_images, anns = [], []
    for img_id, (img, frame_anns) in enumerate(zip(images, per_image, strict=True), start=1):
        doc_images.append({"id": img_id, **img})
        for a in frame_anns:
            anns.append({"id": len(anns) + 1, "image_id": img_id, **a})
    return {
        "info": {"description": "tuilabel export: walkable paths", "version": "1.0"},
        "licenses": [],
        "images": doc_images,
        "annotations": anns,
        "categories": [{"id": 1, "name": LABEL, "supercategory": "trail"}],
    }


# --------------------------------------------------------------------------- YOLO


def yolo_lines(
    label: FrameLabel, shape: PathShape, tolerance: float = 0.5, own_widths: bool = True
) -> list[str]:
    """Ultralytics segmentation lines: ``0 x1 y1 x2 y2 …`` normalised, one per polygon of
    each path (a path clipped into pieces by the frame gives several)."""
    w, h = shape.size_wh
    lines = []
    for p in label.paths:
        poly = path_polygon(p.xy, own_shape(p, shape, own_widths))
        parts = poly.geoms if isinstance(poly, MultiPolygon) else [poly]
        for part in parts:
            if not isinstance(part, Polygon) or part.is_empty or part.area <= 0:
                continue
            ring = part.simplify(tolerance, preserve_topology=True).exterior.coords[:-1]
            if len(ring) < 3:
                continue
            nums = " ".join(f"{x / w:.6f} {y / h:.6f}" for x, y in ring)
            lines.append(f"0 {nums}")
    return lines


def yolo_data_yaml(train: list[str], val: list[str]) -> str:
    """Ultralytics' ``data.yaml``: the image folders (relative to the dataset's folder) to
    train on and to validate on; no ``val`` given: the training images (no held-out set).

    No ``path:`` key, so that Ultralytics takes the folder of this file as the root: with
    ``path: .`` it took its own ``datasets_dir`` setting (before 8.3.134) or the folder it
    was started in (since), never this one (``check_det_dataset``)."""

    def block(key: str, folders: list[str]) -> str:
        return f"{key}:\n" + "".join(f"  - {f}\n" for f in folders)

    return (
        "# tuilabel export: Ultralytics segmentation dataset (data=this file; its folder is\n"
        "# the root; before Ultralytics 8.3.134 give data= as an absolute path)\n"
        + block("train", train)
        + block("val", val or train)
        + f"names:\n  0: {LABEL}\n"
    )


# --------------------------------------------------------------------------- CVAT (writing)


def _points(xy: np.ndarray) -> str:
    return ";".join(f"{format_number(x)},{format_number(y)}" for x, y in xy)


def cvat_video_xml(labels: Labels, name: str, n_frames: int, size_wh: tuple[int, int]) -> str:
    """The labels as a CVAT for video 1.1 document: a polyline track per path index."""
    w, h = size_wh
    tracks = max((len(labels[f].paths) for f in labels.frames), default=0)
    out = [
        '<?xml version="1.0" encoding="utf-8"?>',
        "<annotations>",
        "  <version>1.1</version>",
        "  <meta>",
        "    <task>",
        "      <id>0</id>",
        f"      <name>{escape(name)}</name>",
        f"      <size>{n_frames}</size>",
        "      <mode>interpolation</mode>",
        "      <overlap>0</overlap>",
        "      <start_frame>0</start_frame>",
        f"      <stop_frame>{max(0, n_frames - 1)}</stop_frame>",
        "      <labels>",
        "        <label>",
        f"          <name>{LABEL}</name>",
        "          <type>polyline</type>",
        "          <attributes>",
        _attr_spec("source", "select", "manual", "\n".join(SOURCES)),
        _attr_spec("width", "text", "", ""),
        _attr_spec("pids", "text", "", ""),
        "          </attributes>",
        "        </label>",
        "      </labels>",
        "      <original_size>",
        f"        <width>{w}</width>",
        f"        <height>{h}</height>",
        "      </original_size>",
        "    </task>",
        "  </meta>",
    ]
    frames = sorted(labels.frames)
    for t in range(tracks):
        out.append(f'  <track id="{t}" label="{LABEL}" source="manual">')
        prev: int | None = None
        for f in frames:
            paths = labels[f].paths
            if t >= len(paths) or len(paths[t]) == 0:
                continue
            if prev is not None and f > prev + 1:
                out.append(_outside(prev + 1, labels[prev].paths[t]))
            p = paths[t]
            key = "1" if p.source in ("manual", "copied") else "0"
            out.append(
                f'    <polyline frame="{f}" keyframe="{key}" outside="0" occluded="0" '
                f'points="{_points(p.xy)}" z_order="0">'
            )
            out.extend(_shape_attrs(p))
            out.append("    </polyline>")
            prev = f
        if prev is not None and prev + 1 < n_frames:
            out.append(_outside(prev + 1, labels[prev].paths[t]))
        out.append("  </track>")
    out.append("</annotations>")
    return "\n".join(out) + "\n"


def _attr_spec(name: str, kind: str, default: str, values: str) -> str:
    return (
        f"            <attribute><name>{name}</name><mutable>True</mutable>"
        f"<input_type>{kind}</input_type><default_value>{escape(default)}</default_value>"
        f"<values>{escape(values)}</values></attribute>"
    )


def _shape_attrs(p: PathLabel) -> list[str]:
    width = "" if p.width is None else format_number(p.width)
    return [
        f'      <attribute name="source">{p.source}</attribute>',
        f'      <attribute name="width">{width}</attribute>',
        f'      <attribute name="pids">{" ".join(str(i) for i in p.ids)}</attribute>',
    ]


def _outside(frame: int, last: PathLabel) -> str:
    """Where a path ends: CVAT's ``outside`` shape (at the last points, as CVAT writes it)."""
    return (
        f'    <polyline frame="{frame}" keyframe="1" outside="1" occluded="0" '
        f'points="{_points(last.xy)}" z_order="0">\n'
        + "\n".join(_shape_attrs(last))
        + "\n    </polyline>"
    )


# --------------------------------------------------------------------------- CVAT (reading)


@dataclass
class _Node:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[_Node] = field(default_factory=list)
    text: str = ""

    def find(self, *path: str) -> _Node | None:
        node: _Node | None = self
        for tag in path:
            node = next((c for c in node.children if c.tag == tag), None) if node else None
        return node


def _parse_xml(text: str, name: str) -> _Node:
    """A small element tree whose nodes know their line (for one-line errors)."""
    parser = xml.parsers.expat.ParserCreate()
    root = _Node("", {}, 0)
    stack = [root]

    def start(tag, attrs):
        node = _Node(tag, dict(attrs), parser.CurrentLineNumber)
        stack[-1].children.append(node)
        stack.append(node)

    def end(tag):
        stack.pop()

    def chars(data):
        stack[-1].text += data

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars

    def doctype(*_):
        # No DTDs: nothing in a CVAT file needs one, and entity tricks are refused.
        raise LabelFileError(f"{name}:{parser.CurrentLineNumber}: a DOCTYPE is not CVAT XML")

    parser.StartDoctypeDeclHandler = doctype
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as e:
        raise LabelFileError(
            f"{name}:{e.lineno}: not XML ({xml.parsers.expat.errors.messages[e.code]})"
        ) from None
    if not root.children or root.children[0].tag != "annotations":
        got = root.children[0].tag if root.children else "nothing"
        raise LabelFileError(f"{name}: not CVAT XML (the root is <{got}>, expected <annotations>)")
    return root.children[0]


@dataclass
class CvatImport:
    """What :func:`read_cvat` found."""

    labels: Labels
    size_wh: tuple[int, int] | None  # from the file's meta or image tags
    task: str  # the task's name (a video's stem, usually)
    resampled: int = 0  # lines of more than ten points, resampled to ten
    skipped: dict[str, int] = field(default_factory=dict)  # shapes other than polylines
    mode: str = ""  # "video" or "images"


SHAPES = ("box", "polygon", "points", "cuboid", "ellipse", "mask", "skeleton", "tag", "tags")


def read_cvat(
    path: str | Path,
    n_frames: int | None = None,
    size_wh: tuple[int, int] | None = None,
) -> CvatImport:
    """Polylines of a CVAT for video 1.1 (tracks) or CVAT for images 1.1 (per image) file.

    A track or an image's polylines become paths in file order. More than ten points on a
    line are resampled to ten along its length (counted in ``resampled``); other shapes are
    counted in ``skipped``. A frame outside ``n_frames``, or a point outside ``size_wh`` (or
    the file's own frame size), is an error naming its line.
    """
    name = str(path)
    root = _parse_xml(read_text_file(Path(path), "CVAT XML file"), name)
    task = root.find("meta", "task") or root.find("meta", "job")
    task_name = ""
    if task is not None and task.find("name") is not None:
        task_name = task.find("name").text.strip()
    if size_wh is None and task is not None:
        orig = task.find("original_size")
        if orig is not None and orig.find("width") is not None:
            size_wh = (_int(orig.find("width"), name), _int(orig.find("height"), name))
    frames: dict[int, list[tuple[int, PathLabel]]] = {}
    result = CvatImport(Labels(), size_wh, task_name)
    tracks = [c for c in root.children if c.tag == "track"]
    images = [c for c in root.children if c.tag == "image"]
    result.mode = "video" if tracks or not images else "images"
    for order, tr in enumerate(tracks):
        for shape in tr.children:
            if shape.tag != "polyline":
                if shape.tag in SHAPES:
                    result.skipped[shape.tag] = result.skipped.get(shape.tag, 0) + 1
                continue
            if shape.attrs.get("outside", "0") == "1":
                continue
            f = _frame(shape.attrs.get("frame"), shape, name, n_frames)
            frames.setdefault(f, []).append((order, _path(shape, name, size_wh, result)))
    for img in images:
        f = _frame(img.attrs.get("id"), img, name, n_frames)
        img_size = size_wh
        if img_size is None and "width" in img.attrs:
            img_size = (_intv(img.attrs["width"], img, name), _intv(img.attrs["height"], img, name))
            result.size_wh = result.size_wh or img_size
        for order, shape in enumerate(img.children):
            if shape.tag != "polyline":
                if shape.tag in SHAPES:
                    result.skipped[shape.tag] = result.skipped.get(shape.tag, 0) + 1
                continue
            frames.setdefault(f, []).append((order, _path(shape, name, img_size, result)))
    for f, paths in frames.items():
        ordered = sorted(paths, key=lambda t: t[0])
        if result.mode == "video":
            # Track i is path i in every frame (path numbers are identities): a frame where
            # track 0 is outside keeps track 1 as path 1, after an empty path.
            at = dict(ordered)
            ordered = [(i, at.get(i)) for i in range(max(at) + 1)]
        result.labels.frames[f] = FrameLabel.placed(p for _, p in ordered)
    return result


def _int(node: _Node, name: str) -> int:
    return _intv(node.text.strip(), node, name)


def _intv(raw: str | None, node: _Node, name: str) -> int:
    try:
        v = int(str(raw).strip())
    except ValueError:
        raise LabelFileError(
            f"{name}:{node.line}: <{node.tag}> {show(raw)} is not a whole number"
        ) from None
    if v < 0:
        raise LabelFileError(f"{name}:{node.line}: <{node.tag}> {v} is negative")
    return v


def _frame(raw: str | None, node: _Node, name: str, n_frames: int | None) -> int:
    if raw is None:
        raise LabelFileError(f"{name}:{node.line}: <{node.tag}> has no frame number")
    f = _intv(raw, node, name)
    if n_frames is not None and f >= n_frames:
        raise LabelFileError(
            f"{name}:{node.line}: frame {f} is outside the video (frames 0..{n_frames - 1})"
        )
    return f


def _path(node: _Node, name: str, size_wh, result: CvatImport) -> PathLabel:
    raw = node.attrs.get("points", "")
    try:
        xy = np.array(
            [[float(v) for v in pair.split(",")] for pair in raw.split(";") if pair.strip()],
            float,
        ).reshape(-1, 2)
    except ValueError:
        raise LabelFileError(
            f"{name}:{node.line}: points {show(raw)} are not x,y;x,y;… numbers"
        ) from None
    if not len(xy) or not np.isfinite(xy).all():
        raise LabelFileError(f"{name}:{node.line}: points {show(raw)} are not finite x,y pairs")
    if size_wh is not None:
        bad = ~inside_frame(xy, size_wh)  # where our reader takes points
        if bad.any():
            x, y = xy[np.flatnonzero(bad)[0]]
            raise LabelFileError(f"{name}:{node.line}: point {outside_text(x, y, size_wh)}")
    attrs = {c.attrs.get("name", ""): c.text.strip() for c in node.children if c.tag == "attribute"}
    source = attrs.get("source", "")
    if source not in SOURCES:
        source = "manual" if node.attrs.get("keyframe", "1") == "1" else "tracked"
    width = None
    if attrs.get("width"):
        try:
            width = float(attrs["width"])
        except ValueError:
            raise LabelFileError(
                f"{name}:{node.line}: width {show(attrs['width'])} is not a number"
            ) from None
        if not (math.isfinite(width) and width >= 0):
            raise LabelFileError(f"{name}:{node.line}: width {show(width)} must be >= 0")
    ids: list[int] | None = None
    if attrs.get("pids"):
        try:
            ids = [int(v) for v in attrs["pids"].split()]
        except ValueError:
            ids = None
        if ids is not None and (len(ids) != len(xy) or len(set(ids)) != len(ids)):
            ids = None
    if len(xy) > MAX_POINTS:
        xy = point_at_fraction(xy, np.linspace(0, 1, MAX_POINTS))
        ids = None
        result.resampled += 1
    return PathLabel(tuple(map(tuple, xy.tolist())), tuple(ids or range(len(xy))), source, width)
