"""The labeler's key bindings, as data: each has an id, default keys and a description.

The help screen is generated from this table; a TOML config file remaps any binding by id::

    [keys]
    add_point = "space,a"
    track = "t"

    [settings]
    track_frames = 30
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from textual.binding import Binding

from ..core.errors import TuilabelError
from ..core.values import BadValue, number, show


@dataclass(frozen=True)
class Key:
    id: str
    keys: str  # comma-separated Textual key names
    action: str
    description: str
    show: bool = False  # in the footer
    group: str = "edit"
    footer: str = ""  # the footer's short label (default: the description)


KEYS: tuple[Key, ...] = (
    Key("cursor_left", "left,h", "move(-1,0)", "cursor / grabbed point left", group="move"),
    Key("cursor_right", "right,l", "move(1,0)", "cursor / grabbed point right", group="move"),
    Key("cursor_up", "up,k", "move(0,-1)", "cursor / grabbed point up", group="move"),
    Key("cursor_down", "down,j", "move(0,1)", "cursor / grabbed point down", group="move"),
    Key("fine_left", "shift+left,H", "fine(-1,0)", "one source pixel left", group="move"),
    Key("fine_right", "shift+right,L", "fine(1,0)", "one source pixel right", group="move"),
    Key("fine_up", "shift+up,K", "fine(0,-1)", "one source pixel up", group="move"),
    Key("fine_down", "shift+down,J", "fine(0,1)", "one source pixel down", group="move"),
    Key("jump_left", "ctrl+left", "jump(-1,0)", "five cells left", group="move"),
    Key("jump_right", "ctrl+right", "jump(1,0)", "five cells right", group="move"),
    Key("jump_up", "ctrl+up", "jump(0,-1)", "five cells up", group="move"),
    Key("jump_down", "ctrl+down", "jump(0,1)", "five cells down", group="move"),
    Key(
        "shift_left",
        "left_curly_bracket",
        "shift_line(-1)",
        "shift the line a cell left (from the grabbed point on)",
        group="move",
    ),
    Key(
        "shift_right",
        "right_curly_bracket",
        "shift_line(1)",
        "shift the line a cell right (from the grabbed point on)",
        group="move",
    ),
    Key(
        "add_point", "space", "add_point", "add a point at the cursor (far end)", True, footer="add"
    ),
    Key(
        "extend",
        "e",
        "extend_point",
        "add the next point along the path, grabbed to adjust",
        True,
        footer="extend",
    ),
    Key(
        "insert",
        "m",
        "insert_point",
        "insert a point midway after the grabbed one (or nearest)",
    ),
    Key("grab_next", "tab", "grab(1)", "grab the next point", True, footer="grab"),
    Key("grab_prev", "shift+tab", "grab(-1)", "grab the previous point"),
    Key("release", "enter,escape", "release", "release the point / cancel tracking"),
    Key("delete_point", "x,delete", "delete_point", "delete the grabbed (or last) point"),
    Key("copy", "c", "copy_previous", "copy the nearest labeled frame before (every path)"),
    Key("new_path", "plus", "new_path", "start another path, its first point at the cursor"),
    Key("switch_path", "s", "switch_path(1)", "make the next path of this frame the active one"),
    Key("delete_path", "D", "delete_path", "delete the active path on this frame"),
    Key("track", "t", "track", "track forward N frames", True, "track", footer="track"),
    Key("next_frame", "full_stop", "step(1)", "next frame", True, "navigate", footer="next"),
    Key("prev_frame", "comma", "step(-1)", "previous frame", True, "navigate", footer="prev"),
    Key("skip_forward", "greater_than_sign", "skip(1)", "skip K frames forward", False, "navigate"),
    Key("skip_back", "less_than_sign", "skip(-1)", "skip K frames back", False, "navigate"),
    Key("goto", "g", "goto", "go to frame ...", False, "navigate"),
    Key(
        "next_attention",
        "n",
        "attention(1)",
        "next frame needing attention",
        True,
        "navigate",
        footer="attention",
    ),
    Key(
        "prev_attention",
        "N",
        "attention(-1)",
        "previous frame needing attention",
        False,
        "navigate",
    ),
    Key(
        "play",
        "p",
        "play",
        "play / pause (a stop goes back by the stop_rewind setting)",
        True,
        "navigate",
        footer="play",
    ),
    Key("slower", "minus", "speed(-1)", "slower playback and review", False, "navigate"),
    Key("faster", "equals_sign", "speed(1)", "faster playback and review", False, "navigate"),
    Key(
        "review",
        "r",
        "review",
        "review: play the frames the last track made (p stops)",
        True,
        "navigate",
        footer="review",
    ),
    Key(
        "narrower",
        "left_square_bracket",
        "width(-1)",
        "narrower path (the active one where a frame has several)",
        group="track",
    ),
    Key(
        "wider",
        "right_square_bracket",
        "width(1)",
        "wider path (the active one where a frame has several)",
        group="track",
    ),
    Key("blend", "b", "toggle_blend", "backward blend on commit: on/off", group="track"),
    Key("overlay", "o", "toggle_overlay", "show / hide overlays", group="view"),
    Key("issues", "i", "issues", "issues and notes for this video", True, "view", footer="issues"),
    Key("undo", "u", "undo", "undo", True, footer="undo"),
    Key("redo", "ctrl+r", "redo", "redo"),
    Key("help", "question_mark,f1", "help", "help: every binding", True, "view", footer="help"),
    Key("next_video", "ctrl+n", "next_video", "next unfinished video (project)", False, "view"),
    Key(
        "next_free",
        "ctrl+u",
        "next_video(True)",
        "next unfinished video no one else labels or has open (project)",
        False,
        "view",
    ),
    Key("video_list", "ctrl+l", "video_list", "the video list (project)", False, "view"),
    Key("quit", "q", "quit_app", "save and quit", True, "view", footer="quit"),
    # tuilabel adjudicate only (these keys act there instead of the labeler's)
    Key("take_a", "1", "take('a')", "take A's paths for this frame", True, "adjudicate", "A"),
    Key("take_b", "2", "take('b')", "take B's paths for this frame", True, "adjudicate", "B"),
    Key(
        "take_mean",
        "3",
        "take('mean')",
        "take the mean line of A's and B's",
        True,
        "adjudicate",
        "mean",
    ),
    Key(
        "next_worst",
        "n",
        "worst(1)",
        "next undecided frame, worst agreement first",
        True,
        "adjudicate",
        "worst",
    ),
    Key(
        "prev_worst",
        "N",
        "worst(-1)",
        "previous undecided frame in that order",
        False,
        "adjudicate",
    ),  # fmt: skip
)

GROUPS = {
    "move": "Cursor and points",
    "edit": "Editing",
    "track": "Tracking and path",
    "navigate": "Frames",
    "view": "View",
    "adjudicate": "Adjudication (tuilabel adjudicate: n / N instead of attention)",
}

#: The mouse over the frame view, where the terminal reports it (the keys do all of it too).
MOUSE = (
    ("click", "on a point: grab it (its path becomes the active one); elsewhere: add a "
     "point there, at the far end of the active path, grabbed (in the lowest cell: on "
     "the bottom row)"),
    ("drag", "move the grabbed point (one undo step; in the lowest cell: on the bottom row)"),
    ("wheel", "next / previous frame"),
)  # fmt: skip

#: Groups whose keys act only on the adjudication screen.
ADJUDICATION_GROUPS = frozenset({"adjudicate"})


_DISPLAY = {
    "full_stop": ".",
    "comma": ",",
    "greater_than_sign": ">",
    "less_than_sign": "<",
    "left_square_bracket": "[",
    "right_square_bracket": "]",
    "question_mark": "?",
    "left_curly_bracket": "{",
    "right_curly_bracket": "}",
    "minus": "-",
    "equals_sign": "=",
    "plus": "+",
}


def key_display(keys: str) -> str:
    """Key names as a person reads them: ``full_stop,comma`` -> ``.  ,``."""
    return "  ".join(_DISPLAY.get(k.strip(), k.strip()) for k in keys.split(","))


#: The footer's first keys: how to get help and how to leave, seen at any width (at 80
#: columns the footer ends after "n attention": these two, last, were cut off).
FOOTER_FIRST = ("help", "quit")


def bindings(adjudication: bool = False) -> list[Binding]:
    """The labeler's bindings, in the footer's order; ``adjudication``: those the
    adjudication screen adds."""
    keys = [k for k in KEYS if (k.group in ADJUDICATION_GROUPS) == adjudication]
    keys.sort(key=lambda k: k.id not in FOOTER_FIRST)  # stable: the rest keep their order
    return [
        Binding(
            k.keys, k.action, k.footer or k.description, show=k.show, id=k.id, tooltip=k.description
        )
        for k in keys
    ]


@dataclass
class Config:
    keymap: dict[str, str]
    settings: dict[str, object]


def load_config(path: Path | None) -> Config:
    """Read the TOML config (``--config``, else ``~/.config/tuilabel/config.toml`` if any)."""
    from .session import Settings

    if path is None:
        path = Path.home() / ".config" / "tuilabel" / "config.toml"
        if not path.exists():
            return Config({}, {})
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TuilabelError(f"{path}: no such config file") from None
    except IsADirectoryError:
        raise TuilabelError(f"{path}: is a folder, expected a TOML config file") from None
    except UnicodeDecodeError as e:
        raise TuilabelError(f"{path}: not UTF-8 text (byte {e.start})") from None
    except OSError as e:
        raise TuilabelError(f"{path}: cannot read ({e.strerror or e})") from None
    except (tomllib.TOMLDecodeError, RecursionError) as e:
        raise TuilabelError(f"{path}: not valid TOML ({show(str(e), 120)})") from None
    keys = data.get("keys", {})
    ids = {k.id for k in KEYS}
    bad = [k for k in keys if k not in ids]
    if bad:
        raise TuilabelError(
            f"{path}: [keys] has unknown binding id(s) {', '.join(bad)}; "
            f"known: {', '.join(sorted(ids))}"
        )
    for k, v in keys.items():
        if not isinstance(v, str) or not v.strip():
            raise TuilabelError(f"{path}: [keys] {k} must be a string of key names")
    settings = data.get("settings", {})
    if not isinstance(settings, dict) or not isinstance(keys, dict):
        raise TuilabelError(f"{path}: [keys] and [settings] must be tables")
    known = {f.name: f.type for f in fields(Settings)}
    bad = [k for k in settings if k not in known]
    if bad:
        raise TuilabelError(
            f"{path}: [settings] has unknown key(s) {', '.join(bad)}; known: {', '.join(known)}"
        )
    return Config(dict(keys), {k: _setting(path, k, v) for k, v in settings.items()})


#: Each setting's range: (low, high, whole number); booleans are checked as booleans.
SETTING_RANGES: dict[str, tuple[float, float, bool]] = {
    "track_frames": (1, 100_000, True),
    "skip_frames": (1, 1_000_000, True),
    "idle_seconds": (1, 86_400, False),
    "max_width": (10, 100_000, False),
    "width_step": (1, 10_000, False),
    "fine_palette_seconds": (0, 3_600, False),
    "playback_speed": (0.1, 16, False),
    "stop_rewind": (0, 10, False),
}


def _setting(path: Path, key: str, value: object) -> object:
    """A ``[settings]`` value checked by the shared number parser (finite, in range)."""
    if key in SETTING_RANGES:
        lo, hi, whole = SETTING_RANGES[key]
        if isinstance(value, str):  # TOML says what type it is: "30" is text, not a number
            raise TuilabelError(
                f"{path}: [settings] {key} = {show(value)}: expected a number, not text"
            )
        try:
            return number(value, f"[settings] {key}", lo=lo, hi=hi, integer=whole)
        except BadValue as e:
            raise TuilabelError(f"{path}: {e}") from None
    if not isinstance(value, bool):
        raise TuilabelError(f"{path}: [settings] {key} = {show(value)}: expected true or false")
    return value
