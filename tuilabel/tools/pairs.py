"""Finding label files, the videos they belong to, and pairing two annotators' files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..core.errors import TuilabelError
from ..core.frames import IMAGE_SUFFIXES, VIDEO_SUFFIXES, open_frames, walk_project

LABEL_SUFFIX = ".labels.csv"


def video_key(label_file: Path) -> str:
    """The video a label file belongs to, by name: ``walk.ann.labels.csv`` -> ``walk``.

    A plain ``walk.csv`` belongs to ``walk``.
    """
    name = label_file.name
    if name.endswith(LABEL_SUFFIX):
        base = name[: -len(LABEL_SUFFIX)]
        return base.rsplit(".", 1)[0] if "." in base else base
    return name[:-4] if name.lower().endswith(".csv") else name


def annotator_of(label_file: Path) -> str | None:
    name = label_file.name
    if name.endswith(LABEL_SUFFIX):
        base = name[: -len(LABEL_SUFFIX)]
        return base.rsplit(".", 1)[1] if "." in base else None
    return None


def label_files(folder: Path) -> list[Path]:
    return sorted(
        p
        for p in folder.iterdir()
        if p.is_file()
        and not p.name.startswith(".")  # macOS's ._NAME files, our own .partial files
        and p.name.lower().endswith(".csv")
        and p.name != "schema.csv"
        and not p.name.endswith(".truth.csv")
        and not p.name.endswith(".camera.csv")
    )


def keyed_label_files(folder: Path) -> list[tuple[str, Path]]:
    """The label files in ``folder`` and its subfolders, each with the video it belongs to
    named by its path below ``folder`` (``2026-06-01/GX010001``): a project's tree, where
    two cards' GX010001 are two videos. In subfolders only ``*.labels.csv`` files count
    (as the labeler names them: a report's CSV down there is no label file); hidden
    folders are left out, as the labeler's list leaves them."""
    out = [(video_key(f), f) for f in label_files(folder)]
    for root, files in walk_project(folder):
        if root == folder:
            continue
        rel = root.relative_to(folder).as_posix()
        out += [
            (f"{rel}/{video_key(Path(f))}", root / f) for f in files if f.endswith(LABEL_SUFFIX)
        ]
    return out


def find_video(key: str, folders: list[Path]) -> Path | None:
    """``key.<video suffix>`` or an image folder ``key/`` in any of ``folders``."""
    for folder in folders:
        for suffix in VIDEO_SUFFIXES:
            for cand in (folder / f"{key}{suffix}", folder / f"{key}{suffix.upper()}"):
                if cand.is_file():
                    return cand
        d = folder / key
        if d.is_dir() and any(p.suffix.lower() in IMAGE_SUFFIXES for p in d.iterdir()):
            return d
    return None


def video_size(video: Path | None, default: tuple[int, int]) -> tuple[int, int]:
    if video is None:
        return default
    with open_frames(video, cache_bytes=0) as src:
        return src.info.size_wh


@dataclass(frozen=True)
class Pair:
    key: str
    a: Path
    b: Path


def pair_label_files(
    a: Path, b: Path, annotators: tuple[str, str] | None = None
) -> tuple[list[Pair], list[Path]]:
    """Two label files of one video, or two folders paired by video; (pairs, unpaired).
    ``annotators`` (A's name, B's): in the folders, only their files
    (``VIDEO.NAME.labels.csv``), so that A and B may be one folder holding both, as the
    labeler leaves them beside the videos (two files are taken as given)."""
    a, b = Path(a), Path(b)
    for p in (a, b):
        if not p.exists():
            raise TuilabelError(f"{p}: no such label file or folder")
    if a.is_file() and b.is_file():
        return [Pair(video_key(a), a, b)], []
    if a.is_dir() and b.is_dir():
        name_a, name_b = annotators or (None, None)
        fa = _by_key(a, name_a)
        fb = _by_key(b, name_b)
        pairs = [Pair(k, fa[k], fb[k]) for k in sorted(set(fa) & set(fb))]
        unpaired = [fa[k] for k in sorted(set(fa) - set(fb))] + [
            fb[k] for k in sorted(set(fb) - set(fa))
        ]
        if not pairs:
            whose = f" of {name_a} and {name_b}" if annotators else ""
            raise TuilabelError(f"{a} and {b}: no label files{whose} of the same video in both")
        return pairs, unpaired
    raise TuilabelError(f"{a}, {b}: give two label files, or two folders of label files")


def _by_key(folder: Path, annotator: str | None = None) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for k, f in keyed_label_files(folder):
        if annotator is not None and annotator_of(f) != annotator:
            continue
        if k in out:
            raise TuilabelError(
                f"{folder}: two label files for video {k!r} ({out[k].name}, "
                f"{f.name}); keep one annotator's files per folder, or name the two with "
                "--annotators A_NAME B_NAME"
            )
        out[k] = f
    return out
