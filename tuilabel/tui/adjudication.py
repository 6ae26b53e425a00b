"""Adjudication: two annotators' paths side by side, worst frames first, one consensus file.

``tuilabel adjudicate VIDEO A B`` opens the labeler on a consensus label file (OUT) with A's
and B's paths drawn under it. On opening, every frame A or B labeled that OUT lacks gets the
mean line (:mod:`tuilabel.core.consensus`); where A and B agree (IoU at or above the
threshold) it is decided ``auto``, elsewhere it waits for a person. ``n`` / ``N`` visit the
undecided frames worst first; ``1`` / ``2`` / ``3`` take A's paths, B's, or the mean; any
edit key edits the frame as the labeler does (tracking included) and decides it ``edited``.
OUT is an ordinary label file with a trailing ``decided`` column.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from ..core.consensus import consensus_start, frame_ious, mean_frame, worst_first
from ..core.errors import TuilabelError
from ..core.labels import FrameLabel, Labels, read_labels
from ..core.lk import TrackConfig
from ..core.schema import schema_path
from ..core.store import LabelStore, load_labels
from .app import LabelerApp, check_writable, is_image_folder
from .keymap import bindings
from .overlay import A_COLOUR, B_COLOUR, CONSENSUS, Layer
from .screens import LabelScreen, VideoEntry
from .session import (
    CONSENSUS_NAME,
    Session,
    Settings,
    SharedFrames,
    check_annotator,
    default_label_path,
)

#: Frames at or above this IoU of A and B are decided without a person (``--below``).
DEFAULT_BELOW = 0.9
OUT_HINT = "; -o OUT puts the consensus file and the adjudication's row in a folder you can write"

#: The schema row of an adjudication: the adjudicator's name and this, so that its time is
#: not added to their own labeling of the video.
SCHEMA_SUFFIX = ".adjudication"

CHOICES = {"a": "A's paths", "b": "B's paths", "mean": "the mean line"}


def consensus_path(video: Path) -> Path:
    """``<folder>/<video stem>.consensus.labels.csv``, beside the video."""
    return default_label_path(Path(video), CONSENSUS_NAME)


@dataclass
class AdjudicationSession(Session):
    """A labeling session on a consensus file, with the two annotators' labels beside it."""

    a: Labels = field(default_factory=Labels)
    b: Labels = field(default_factory=Labels)
    names: tuple[str, str] = ("A", "B")
    below: float = DEFAULT_BELOW

    def __post_init__(self) -> None:
        super().__post_init__()
        # The same width and horizon as `tuilabel agree` scores frames with.
        self.ious = frame_ious(self.a, self.b, self.shape)
        self.order = worst_first(self.ious)
        self.rank = {f: i for i, f in enumerate(self.order)}
        edits, decided = consensus_start(
            self.a, self.b, self.labels, self.ious, self.below, self.shape
        )
        self.labels.with_decided = True
        if edits or decided:
            self.store.commit(edits, decided)
        self.store.save()  # OUT covers every frame from the start (and says so on disk)
        pending = self.pending()
        self.frame = pending[0] if pending else (self.order[0] if self.order else 0)
        self.path_idx = min(self.path_numbers(), default=0)

    def opening_frame(self) -> int:
        """(Set once the frames to decide are known: the first of them.)"""
        return 0

    # ------------------------------------------------------------------ state

    def pending(self) -> list[int]:
        """Frames still to decide, worst first."""
        decided = self.labels.decided
        return [f for f in self.order if f not in decided]

    def left(self) -> int:
        decided = self.labels.decided
        return len(self.ious) - sum(1 for f in decided if f in self.ious)

    def reference_layers(self) -> list[Layer]:
        out = []
        for labels, colour in ((self.a, A_COLOUR), (self.b, B_COLOUR)):
            lab = labels.get(self.frame)
            if lab is not None:
                out.append(Layer([p.xy for p in lab.paths], [p.width for p in lab.paths], colour))
        return out

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        how = self.labels.decided.get(self.frame)
        return [
            (A_COLOUR, f"A {self.names[0]}"),
            (B_COLOUR, f"B {self.names[1]}"),
            (CONSENSUS, f"consensus: {how or 'undecided'}"),
        ]

    def mode_fields(self) -> list[tuple[int, str]]:
        f = self.frame
        if f in self.ious:
            agree = f"A|B IoU {self.ious[f]:.2f} (rank {self.rank[f] + 1}/{len(self.order)})"
        else:
            agree = "A|B: neither labeled this frame"
        how = self.labels.decided.get(f)
        state = f"decided {how}" if how else ("undecided" if f in self.labels else "unlabeled")
        # The agreement outranks all but the frame and the state: it is what the adjudicator
        # decides on (at 80 columns the left count and the decision go first).
        return [(1, agree), (2, state), (3, f"{self.left()} to decide")]

    # ------------------------------------------------------------------ deciding

    def take(self, which: str) -> bool:
        """Decide this frame: A's paths (``a``), B's (``b``) or their mean (``mean``)."""
        f = self.frame
        la, lb = self.a.get(f), self.b.get(f)
        if which == "a":
            chosen: FrameLabel | None = la
        elif which == "b":
            chosen = lb
        else:
            chosen = mean_frame(la, lb, self.shape)
        if chosen is None or not chosen.drawn:
            who = {"a": self.names[0], "b": self.names[1]}.get(which, "neither annotator")
            self.last_message = (
                f"{who} has no path on frame {f}: a label file cannot hold a frame decided "
                "empty (take the other, or edit)"
            )
            return False
        self._apply({f: chosen}, f"take {which} on frame {f}", decided={f: which})
        self.pending_blend = None  # a choice is not a keyframe edit to blend back from
        self.grabbed = None
        self.path_idx = min(self.path_numbers(), default=0)
        self.last_message = f"frame {f}: {CHOICES[which]} taken ({self.left()} to decide)"
        return True

    def edit_frame(self, label: FrameLabel) -> None:
        """This frame's paths replaced as the editor's keys would (decided ``edited``)."""
        self._apply({self.frame: label}, f"edit frame {self.frame}")

    def next_worst(self, direction: int) -> int | None:
        """The next (1) or previous (-1) undecided frame in order of rising IoU from this
        one; past the end, round from the other end. None when every frame is decided."""
        pending = self.pending()
        if not pending:
            self.last_message = f"every frame is decided ({len(self.order)} frames)"
            return None
        here = self.rank.get(self.frame)
        if here is None:
            return pending[0] if direction > 0 else pending[-1]
        if direction > 0:
            ahead = [f for f in pending if self.rank[f] > here]
            if ahead:
                return ahead[0]
            self.last_message = "round to the worst undecided frame"
            return pending[0]
        behind = [f for f in pending if self.rank[f] < here]
        if behind:
            return behind[-1]
        self.last_message = "round to the best undecided frame"
        return pending[-1]

    def track_request(self):
        """Tracking in a consensus file stops before a frame a person decided (and at
        keyframes, as ever): it never carries a line over a decision."""
        req = super().track_request()
        if req is not None:
            people = [f for f, how in self.labels.decided.items() if how != "auto"]
            req.stop_at = sorted(set(req.stop_at) | {f for f in people if f > req.start})
        return req


class AdjudicationScreen(LabelScreen):
    """The labeler's screen with the adjudication keys (``n``/``N`` go worst first)."""

    BINDINGS = bindings(adjudication=True)

    def action_take(self, which: str) -> None:
        self._edit(lambda: self.session.take(which))

    def action_worst(self, d: int) -> None:
        self._key()
        f = self.session.next_worst(d)
        if f is not None:
            message = self.session.last_message
            self.go(f)
            self.session.path_idx = min(self.session.path_numbers(), default=0)
            self.session.last_message = message
        self.update_status()


class AdjudicatorApp(LabelerApp):
    """``tuilabel adjudicate``: the labeler on a consensus file; on a folder (project
    mode), the list of its videos that both annotators labeled, each opened so."""

    SHOWS_OTHERS = False  # (A's and B's files are the video's; others' are not asked for)
    LIST_TITLE = (
        " Videos both annotators labeled (enter opens; in a video, ctrl+n goes to the next "
        "with frames to decide, ctrl+l back here)"
    )
    PROGRESS = "decided"
    ALL_DONE = "every video is decided to the end"

    def __init__(
        self,
        video: Path,
        a: Path | None,
        b: Path | None,
        out: Path | None,
        annotator: str,
        below: float = DEFAULT_BELOW,
        settings: Settings | None = None,
        keymap: dict[str, str] | None = None,
        config: TrackConfig | None = None,
        names: tuple[str, str] | None = None,
        labels_dir: Path | None = None,
    ) -> None:
        video = Path(video)
        #: ``--annotators``: A's and B's files are theirs, by name, beside each video (or in
        #: ``labels_dir``, a tree like the project's, as the labeler's ``--out`` leaves them).
        self.names = names
        self.labels_dir = Path(labels_dir) if labels_dir is not None else None
        self.out_given = out is not None
        self.below = below
        if video.is_dir() and not is_image_folder(video):
            if names is None or a is not None or b is not None:
                raise TuilabelError(
                    f"{video}: a folder of videos; name the two annotators with --annotators "
                    "A_NAME B_NAME (not label files)"
                )
            if out is not None and Path(out).is_file():
                raise TuilabelError(f"-o {out}: with a folder of videos, -o is a folder")
            #: With a folder: -o names a folder, the consensus files in the same tree below it.
            self.out_root = Path(out) if out is not None else None
            self.a_path = self.b_path = self.out_path = None
            labels = None
        else:
            self.out_root = None
            if names is not None:
                if a is not None or b is not None:
                    raise TuilabelError("--annotators names A's and B's files: give no A and B")
                a, b = self._files_of(video, self.labels_dir or video.parent)
            if a is None or b is None:
                raise TuilabelError(f"{video}: give A's and B's label files, or --annotators")
            self.a_path, self.b_path = Path(a), Path(b)
            self.out_path = Path(out) if out else consensus_path(video)
            check_inputs(video, self.a_path, self.b_path, self.out_path)
            labels = self.out_path
        settings = settings or Settings()
        settings.blend = False  # a blend would rewrite the frames decided between keyframes
        super().__init__(video, annotator, labels, settings, keymap, config)
        if self.project and not any(self._both(v) for v in self.videos):
            a_name, b_name = names
            raise TuilabelError(
                f"{video}: no video in it or its subfolders has both {a_name}'s and "
                f"{b_name}'s label files (VIDEO.{a_name}.labels.csv, VIDEO.{b_name}.labels.csv"
                + (f" in {self.labels_dir}" if self.labels_dir else " beside the video")
                + ")"
            )

    # ------------------------------------------------------------------ project mode

    def _files_of(self, video: Path, folder: Path) -> tuple[Path, Path]:
        """A's and B's label files of ``video`` (``--annotators``) in ``folder``."""
        assert self.names is not None
        a, b = (folder / default_label_path(video, n).name for n in self.names)
        return a, b

    def files_for(self, video: Path) -> tuple[Path, Path, Path]:
        """A's and B's label files and the consensus file of one of the project's videos:
        each in the subfolder (of ``labels_dir``, of ``-o``) that the video's is of the
        project's, beside the video where those are not given."""
        rel = video.parent.relative_to(self.path)
        a, b = self._files_of(video, self.labels_dir / rel if self.labels_dir else video.parent)
        folder = self.out_root / rel if self.out_root else video.parent
        return a, b, folder / consensus_path(video).name

    def _both(self, video: Path) -> bool:
        a, b, _ = self.files_for(video)
        return a.is_file() and b.is_file()

    def schema_folder(self, video: Path) -> Path:
        """The adjudication's row goes beside the consensus file."""
        if self.project:
            return self.files_for(video)[2].parent
        assert self.out_path is not None
        return self.out_path.parent

    def entries_of(self, videos: list[Path], wait: bool = True) -> list[VideoEntry]:
        """Those of ``videos`` that both annotators labeled, with the share of the
        consensus's frames decided (none before its first opening; ``wait=False``: None
        where its file is not read yet, read behind the list)."""
        entries = []
        for e in super().entries_of([v for v in videos if self._both(v)], wait):
            decided, error, pending = 0.0, e.error, e.pending
            if not error:
                cons = self.files_for(e.path)[2]
                try:
                    if cons.exists():
                        decided = self._unchanged(cons, _decided_share, work=wait)
                        pending = pending or decided is None
                except TuilabelError as err:
                    error, pending = str(err), False
            entries.append(replace(e, labeled=decided, error=error, pending=pending))
        return entries

    def schema_name(self) -> str:
        """The adjudication's row is the adjudicator's name and ``.adjudication``."""
        return check_annotator(self.annotator + SCHEMA_SUFFIX)

    def _open(self, video: Path) -> None:
        from ..core.frames import open_frames

        if self.project:
            self.a_path, self.b_path, self.out_path = self.files_for(video)
            self.refuse_twins(video, self.a_path)
            check_inputs(video, self.a_path, self.b_path, self.out_path)
            if self.out_root is not None:
                self.out_path.parent.mkdir(parents=True, exist_ok=True)
        # The adjudication's schema row goes beside OUT (beside the video by default): with
        # the team's files in the labeler's --out DIR and OUT there too, the row joins the
        # team's schema.csv; beside a video on a read-only share it had no way out.
        check_writable(
            self.out_path.parent,
            f"the consensus file {self.out_path.name}, with the adjudication's row of schema.csv,",
            "" if self.out_given else OUT_HINT,
        )
        source = open_frames(video, random_access=True)
        try:
            size = source.info.size_wh
            a, _ = load_labels(self.a_path, size)
            b, _ = load_labels(self.b_path, size)
            store = LabelStore(self.out_path, size, lock=True, set_aside=self.set_aside)
        except BaseException:
            source.close()
            raise
        try:
            self.session = AdjudicationSession(
                SharedFrames(source),
                store,
                self.schema_name(),
                Path(video).name,
                schema_path(self.out_path.parent),
                self.settings,
                self.track_config,
                a=a,
                b=b,
                names=(self.a_path.name, self.b_path.name),
                below=self.below,
            )
        except BaseException:
            store.close()
            source.close()
            raise
        self.session.title = self.video_name(video)

    def label_screen(self) -> LabelScreen:
        assert self.session is not None
        return AdjudicationScreen(self.session, self.style_cache, self.project)


def _decided_share(consensus: Path) -> float:
    """The share of a consensus file's frames that are decided."""
    lab = read_labels(consensus)
    done = sum(1 for f in lab.frames if f in lab.decided)
    return done / len(lab.frames) if lab.frames else 0.0


def check_inputs(video: Path, a: Path, b: Path, out: Path) -> None:
    """One-line errors before anything opens: inputs that do not exist, an OUT that is A or
    B (it would be written over)."""
    if not video.exists():
        raise TuilabelError(f"{video}: no such video or image folder")
    for p in (a, b):
        if not p.is_file():
            raise TuilabelError(f"{p}: no such label file")
    for p, name in ((a, "A"), (b, "B")):
        if out.exists() and out.resolve() == p.resolve() or out.absolute() == p.absolute():
            raise TuilabelError(
                f"-o {out}: is {name}'s label file; the consensus goes to a file of its own"
            )
