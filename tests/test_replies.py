"""Terminal replies that reach the labeler as keys are dropped; a person's keys are not."""

from __future__ import annotations

import fcntl
import hashlib
import os
import pty
import select
import shutil
import struct
import subprocess
import termios
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tuilabel.tui.replies import ReplyFilter, Verdict, classify

#: Replies as Textual's parser hands them on (the escape dropped, or shown as "^"; the
#: string terminator ESC \ as "^\" or "\").
REPLIES = {
    "DA1": "[?63;1;2;4;6;9;15;16;22;28c",
    "DA1 with ^": "^[?63;1;2;4;6;9;15;16;22;28c",
    "DSR status": "[0n",
    "DSR cursor": "[12;40R",
    "DECRPM": "[?2026;2$y",
    "XTSMGRAPHICS": "[?1;0;256S",
    "CSI t": "[4;700;1400t",
    "kitty _G": "^_Gi=31;OK\\",
    "kitty _G, ^\\": "^_Gi=31;EINVAL:bad^\\",
    "DECRQSS": "^P1$r0m\\",
    "XTVERSION": "^P>|xterm(397)\\",
    "OSC 11, ST": "^]11;rgb:0000/0000/0000\\",
    "OSC 11, BEL": "]11;rgb:0000/0000/0000\x07",
}


@pytest.mark.parametrize("name", REPLIES)
def test_each_reply_kind_is_a_reply_and_each_beginning_of_it_may_be(name):
    chars = REPLIES[name]
    assert classify(chars) is Verdict.REPLY
    for n in range(1, len(chars)):
        assert classify(chars[:n]) is Verdict.MAYBE, chars[:n]


@pytest.mark.parametrize("chars", ["c", "?", "[[", "[c", "]]", "]x", "ab", "^x", "_x", "Px", "[x"])
def test_what_a_person_types_is_keys(chars):
    """Keys of the labeler ('[' narrower, ']' wider, 'c' copy, '?' help), and runs no
    reply begins with: keys. '[c' (no parameter) is a person's two keys, not a CSI reply."""
    assert classify(chars) is Verdict.KEYS or (len(chars) == 1 and classify(chars) is Verdict.MAYBE)
    f = ReplyFilter()
    got = [k for c in chars for k in f.offer(c, c)] + f.flush()
    assert got == list(chars)


def _deliver(f: ReplyFilter, chars: str, pause_after: set[int] = frozenset()) -> list[str]:
    """The keys ``f`` hands on for ``chars``, a wait (flush) after the indices given."""
    out: list[str] = []
    for i, c in enumerate(chars):
        out += f.offer(c, c)
        if i in pause_after:
            out += f.flush()
    return out + f.flush()


def test_a_reply_between_keys_leaves_the_keys_in_order():
    f = ReplyFilter()
    keys = _deliver(f, "x" + REPLIES["DA1"] + "z[" + REPLIES["kitty _G"] + "]")
    assert keys == ["x", "z", "[", "]"] and f.replies == 2


def test_a_key_with_no_character_ends_a_held_run():
    f = ReplyFilter()
    assert f.offer("[", "[") == [] and f.held
    assert f.offer(None, "up") == ["[", "up"] and not f.held


def test_waits_a_person_would_not_notice_for_csi_longer_where_an_escape_follows():
    f = ReplyFilter()
    f.offer("[", "[")
    assert f.wait(0.05, 0.1) == 0.05
    f.flush()
    f.offer("^", "^")
    f.offer("_", "_")
    assert f.wait(0.05, 0.1) == pytest.approx(0.15)


#: A person's keys: the labeler's bindings and more, not "^" (the parser's own mark for an
#: escape: a "^" with a reply right behind it in one burst is read as that reply's escape;
#: no binding uses it).
KEYS = st.text(alphabet="abcdefgijklmnopqrstuvwxyz .,<>+-={}[]?_P0123456789", max_size=20)


@settings(max_examples=300, deadline=None)
@given(KEYS, st.data())
def test_fuzz_replies_between_keys_leave_the_keys_alone_would(keys, data):
    """A person's keys (apart in time: the filter's wait passes between them) with a
    terminal reply of any kind arriving right after any of them, in the same burst: the
    filter hands on exactly the keys, in order, and drops every reply."""
    f = ReplyFilter()
    out, sent = [], 0
    for c in keys:
        out += f.offer(c, c)
        reply = data.draw(st.none() | st.sampled_from(sorted(REPLIES)))
        if reply is not None:
            sent += 1
            for r in REPLIES[reply]:
                out += f.offer(r, r)
        out += f.flush()
    assert out == list(keys)
    assert f.replies == sent


# --------------------------------------------------------------------------- in a pty

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "trail.mp4"
SYNC_QUERY, SYNC_REPLY = b"\x1b[?2026$p", b"\x1b[?2026;2$y"
#: As a terminal sends them: every kind of issue 27, a kitty error and a DCS too.
RAW_REPLIES = [
    b"\x1b[?63;1;2;4;6;9;15;16;22;28c",
    b"\x1b[0n",
    b"\x1b[12;40R",
    b"\x1b[?2026;2$y",
    b"\x1b[?1;0;256S",
    b"\x1b[4;700;1400t",
    b"\x1b_Gi=31;OK\x1b\\",
    b"\x1b_Gi=31;EINVAL:bad\x1b\\",
    b"\x1bP1$r0m\x1b\\",
    b"\x1b]11;rgb:0000/0000/0000\x1b\\",
]
KEYS_SENT = [b" ", b"k", b"k", b"k", b" ", b"k", b"[", b" ", b".", b",", b"l"]


def _label_in_pty(folder: Path, steps: list[bytes]) -> int:
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 45, 160, 0, 0))
    env = {**os.environ, "TERM": "xterm-256color", "TUILABEL_PROBE_TIMEOUT": "0.2"}
    cmd = [shutil.which("tuilabel"), "label", "trail.mp4", "--annotator", "a"]
    proc = subprocess.Popen(
        cmd, cwd=folder, stdin=slave, stdout=slave, stderr=slave, env=env, start_new_session=True
    )
    os.close(slave)

    def drain(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if select.select([master], [], [], 0.02)[0]:
                try:
                    data = os.read(master, 1 << 20)
                except OSError:
                    return
                if SYNC_QUERY in data:
                    os.write(master, SYNC_REPLY)

    try:
        drain(4.0)
        for step in steps:
            os.write(master, step)
            drain(0.3)
        return proc.wait(20)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)


@pytest.mark.skipif(shutil.which("tuilabel") is None, reason="the tuilabel command is needed")
def test_replies_between_keys_leave_the_label_file_as_the_keys_alone(tmp_path):
    """The labeler in a pty, the same keys twice: alone, and with a terminal reply of each
    kind after each key. No screen opens (q quits), nothing is edited that the keys did not
    edit: the label files are byte-identical, and the schema counts the same keys."""
    digests, keys = [], []
    for name, steps in (
        ("keys", KEYS_SENT),
        (
            "replies",
            [b for k, r in zip(KEYS_SENT, RAW_REPLIES + [b""], strict=False) for b in (k, r)],
        ),
    ):
        folder = tmp_path / name
        folder.mkdir()
        shutil.copy(SAMPLE, folder)
        assert _label_in_pty(folder, [s for s in steps if s] + [b"q"]) == 0
        digests.append(hashlib.sha256((folder / "trail.a.labels.csv").read_bytes()).hexdigest())
        keys.append((folder / "schema.csv").read_text().splitlines()[1].rsplit(",", 1)[1])
    assert digests[0] == digests[1]
    assert keys[0] == keys[1] == str(len(KEYS_SENT) + 1)


def test_keys_no_reply_begins_with_pass_at_once():
    f = ReplyFilter()
    assert all(f.passes(c) for c in "gqe.,0123456789 \r?c") and f.passes(None)
    assert not any(f.passes(c) for c in "[]^_P")
    f.offer("[", "[")
    assert not f.passes("g")  # something is held: it must see the next key
