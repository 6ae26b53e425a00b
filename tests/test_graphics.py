"""Sixel and kitty pictures, the terminal probe, and the graphics layer of the labeler.

The sixel encoder is checked against three decoders it shares no code with: the plain
decoder in ``sixel_ref.py`` (always), libsixel's ``sixel2png`` and ImageMagick (where
installed); the fixed palette must come back pixel-exact."""

from __future__ import annotations

import io
import os
import pty
import shutil
import subprocess
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image
from sixel_ref import decode as ref_decode

from tuilabel.tui import kitty, probe, sixel
from tuilabel.tui.graphics import Graphics
from tuilabel.tui.widgets import PREVIEW_STILL_SECONDS

WALK = Path(__file__).resolve().parents[2] / "shared" / "data" / "walks" / "path-walk-a.mp4"


def _images():
    rng = np.random.default_rng(7)
    yield "1x1", rng.integers(0, 256, (1, 1, 3), dtype=np.uint8)
    yield "5x7 noise", rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    yield "6x6 noise", rng.integers(0, 256, (6, 6, 3), dtype=np.uint8)
    yield "13x29 noise", rng.integers(0, 256, (13, 29, 3), dtype=np.uint8)
    flat = np.zeros((20, 1203, 3), np.uint8)
    flat[:, :, 1] = 153
    flat[7:9, 1000:] = 255  # runs of four digits, a band with two colours
    yield "flat wide", flat
    grad = np.zeros((61, 256, 3), np.uint8)
    grad[..., 0] = np.arange(256)[None, :]
    grad[..., 2] = np.arange(61)[:, None] * 4
    yield "gradient", grad
    yield "frame", _frame()


def _frame() -> np.ndarray:
    if WALK.exists():
        cap = cv2.VideoCapture(str(WALK))
        ok, bgr = cap.read()
        cap.release()
        if ok:
            small = cv2.resize(bgr, (640, 360), interpolation=cv2.INTER_AREA)
            return cv2.cvtColor(small, cv2.COLOR_BGR2RGB)
    rng = np.random.default_rng(3)
    return cv2.GaussianBlur(rng.integers(0, 256, (360, 640, 3), dtype=np.uint8), (9, 9), 3)


IMAGES = list(_images())
IDS = [name for name, _ in IMAGES]


# ------------------------------------------------------------------------------ sixel


@pytest.mark.parametrize("img", [im for _, im in IMAGES], ids=IDS)
def test_fixed_palette_decodes_pixel_exact(img):
    data = sixel.encode_rgb(img)
    got, written = ref_decode(data)
    assert written.all()
    np.testing.assert_array_equal(got, sixel.shown_fixed(img))
    # The fixed palette is the nearest 6x6x6 level: never more than half a step off.
    assert np.abs(got.astype(int) - img).max() <= sixel.STEP // 2 + 1


@pytest.mark.parametrize("img", [im for _, im in IMAGES], ids=IDS)
def test_adaptive_palette_decodes_to_its_palette(img):
    idx, pal = sixel.adaptive_indices(img)
    assert len(pal) <= 255
    got, written = ref_decode(sixel.encode(idx, pal))
    assert written.all()
    np.testing.assert_array_equal(got, sixel.representable(pal)[idx])


def test_adaptive_palette_is_finer_on_a_real_frame():
    img = _frame()
    fixed = np.abs(sixel.shown_fixed(img).astype(int) - img).mean()
    idx, pal = sixel.adaptive_indices(img)
    adaptive = np.abs(sixel.representable(pal)[idx].astype(int) - img).mean()
    assert adaptive < fixed / 2, (adaptive, fixed)


def test_transparent_pixels_are_not_written():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (17, 23, 3), dtype=np.uint8)
    mask = np.zeros((17, 23), bool)
    mask[3:9, 4:11] = True
    mask[12:, 20:] = True
    got, written = ref_decode(sixel.encode_rgb(img, transparent=mask))
    np.testing.assert_array_equal(written, ~mask)
    np.testing.assert_array_equal(got[~mask], sixel.shown_fixed(img)[~mask])
    _, none = ref_decode(sixel.encode_rgb(img, transparent=np.ones((17, 23), bool)))
    assert not none.any()
    # A band (six rows) all transparent, as under a message across the frame view: the
    # bands below it stay where they are.
    band = np.zeros((17, 23), bool)
    band[6:12] = True
    got, written = ref_decode(sixel.encode_rgb(img, transparent=band))
    np.testing.assert_array_equal(written, ~band)
    np.testing.assert_array_equal(got[~band], sixel.shown_fixed(img)[~band])


@pytest.mark.parametrize("scale", sixel.PREVIEW_SCALES[1:])
@pytest.mark.parametrize("img", [im for _, im in IMAGES], ids=IDS)
def test_preview_decodes_to_block_means_at_the_pictures_size(img, scale):
    """A preview keeps the picture's size (a 1x1 image too) and shows each block of
    ``scale`` pixels in one colour: per channel, the fixed level of its mean (computed here
    by numpy; a mean halfway between two integers may go either way)."""
    data = sixel.encode_preview(img, scale)
    got, written = ref_decode(data)
    assert got.shape == img.shape and written.all()
    fy, fx = scale
    h, w = img.shape[:2]
    # edge blocks hold fewer pixels: the encoder repeats the edge to fill them
    padded = np.pad(img, ((0, fy), (0, fx), (0, 0)), mode="edge").astype(float)
    level = sixel.representable(sixel.FIXED[: 6 * 36 : 36])[:, 0]  # the six red levels
    for y in range(0, h, fy):
        for x in range(0, w, fx):
            block = got[y : y + fy, x : x + fx].reshape(-1, 3)
            assert (block == block[0]).all()
            mean = padded[y : y + fy, x : x + fx].reshape(-1, 3).mean(axis=0)
            for c in range(3):
                near = (np.floor(mean[c]), np.ceil(mean[c]))
                ok = {level[(int(v) * 5 + 127) // 255] for v in near}
                assert block[0, c] in ok, (y, x, c, mean[c], block[0, c])


def test_encoder_scales_and_masks_any_shape():
    """Random indexed images, each column ``xscale`` and each row ``yscale`` pixels wide,
    cut to any allowed size, with random transparent entries: the decoder sees exactly the
    blown-up image where not transparent, nothing elsewhere, nothing outside."""
    rng = np.random.default_rng(11)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 25, 2))
        k = int(rng.integers(1, 12))
        xs, ys = int(rng.integers(1, 4)), int(rng.choice([1, 2, 3, 6]))
        out_w = int(rng.integers((w - 1) * xs + 1, w * xs + 1))
        out_h = int(rng.integers((h - 1) * ys + 1, h * ys + 1))
        idx = rng.integers(0, k, (h, w)).astype(np.uint8)
        if rng.random() < 0.5:  # long runs
            idx = np.repeat(idx[:, : w // 4 + 1], 4, axis=1)[:, :w].copy()
        hidden = rng.random((h, w)) < 0.25 if rng.random() < 0.5 else None
        pal = sixel.FIXED[rng.permutation(216)[:k]]
        data = sixel.encode(idx, pal, hidden, xscale=xs, width=out_w, yscale=ys, height=out_h)
        got, written = ref_decode(data)
        assert got.shape[:2] == (out_h, out_w)
        big = np.repeat(np.repeat(idx, ys, axis=0), xs, axis=1)[:out_h, :out_w]
        shown = np.ones((h, w), bool) if hidden is None else ~hidden
        shown = np.repeat(np.repeat(shown, ys, axis=0), xs, axis=1)[:out_h, :out_w]
        np.testing.assert_array_equal(written, shown)
        np.testing.assert_array_equal(got[shown], sixel.representable(pal)[big][shown])
    with pytest.raises(ValueError, match="width 9"):
        sixel.encode(np.zeros((2, 3), np.uint8), sixel.FIXED[:1], xscale=2, width=9)
    with pytest.raises(ValueError, match="yscale 4"):
        sixel.encode(np.zeros((2, 3), np.uint8), sixel.FIXED[:1], yscale=4)


def _walk_frames(n: int, size: tuple[int, int]) -> list[np.ndarray]:
    if not WALK.exists():
        pytest.skip(f"no {WALK}: the real walk is needed for a real picture's bytes")
    cap = cv2.VideoCapture(str(WALK))
    out = []
    for _ in range(n):
        ok, bgr = cap.read()
        assert ok
        out.append(cv2.cvtColor(cv2.resize(bgr, size, interpolation=cv2.INTER_AREA), 4))
    cap.release()
    return out


def test_full_screen_pictures_keep_within_the_preview_budget():
    """Issue 27: a 1162x672 frame goes as a preview, coarse enough to stay within the budget
    once the rate control has seen a picture or two; a flat picture goes back to full
    resolution; a still picture (adaptive) and a cursor's rows are full resolution."""
    from tuilabel.tui import graphics as gmod

    g = Graphics("sixel", (7, 14))
    region = (0, 0, 166, 48)
    sizes, scales = [], []
    for rgb in _walk_frames(12, (1162, 672)):
        g.show("frame", region, rgb)
        sizes.append(len(g.take()))
        scales.append(g.preview_scale("frame"))
    assert scales[0] != (1, 1)
    assert max(sizes[2:]) <= gmod.PREVIEW_BYTES + 1024, sizes
    full = len(sixel.encode_rgb(rgb))
    assert full > 1.3 * gmod.PREVIEW_BYTES  # the budget is what made the difference
    flat = np.full_like(rgb, 90)
    for _ in range(len(sixel.PREVIEW_SCALES)):
        g.show("frame", region, flat)
        g.take()
    assert g.preview_scale("frame") == (1, 1)
    g.show("frame", region, rgb, adaptive=True)
    got, _ = ref_decode(g.take())
    idx, pal = sixel.adaptive_indices(rgb)
    np.testing.assert_array_equal(got, sixel.representable(pal)[idx])
    g.update_rows("frame", rgb, (10, 12))
    got, _ = ref_decode(g.take())
    np.testing.assert_array_equal(got, sixel.shown_fixed(rgb[10 * 14 : 12 * 14]))


def test_fixed_frame_fits_the_byte_budget():
    """Issue 10: at most 160 KiB per 640x360 frame with the fixed palette."""
    assert len(sixel.encode_rgb(_frame())) <= 160 * 1024


def _external_decoders():
    out = []
    if shutil.which("sixel2png"):
        out.append(("sixel2png", ["sixel2png"]))
    for name in ("magick", "convert-im6.q16", "convert"):
        path = shutil.which(name)
        if (
            path
            and "ImageMagick"
            in subprocess.run([path, "-version"], capture_output=True, text=True).stdout
        ):
            out.append(("imagemagick", [path, "sixel:-", "png:-"]))
            break
    return out


@pytest.mark.parametrize("tool", ["sixel2png", "imagemagick"])
@pytest.mark.parametrize("name", ["13x29 noise", "flat wide", "frame"])
def test_external_decoders_agree(tool, name):
    decoders = dict(_external_decoders())
    if tool not in decoders:
        pytest.skip(f"{tool} not installed (Debian: libsixel-bin, imagemagick)")
    img = dict(IMAGES)[name]
    cases = [(sixel.encode_rgb(img), sixel.shown_fixed(img))]
    # ImageMagick 6's sixel reader mis-draws wide images whose palette has only a few
    # colours (libsixel and sixel_ref agree with each other there): adaptive checked by it
    # only on images of many colours.
    if tool != "imagemagick" or len(np.unique(img.reshape(-1, 3), axis=0)) > 64:
        cases.append(_adaptive_pair(img))
    for data, want in cases:
        run = subprocess.run(decoders[tool], input=data, capture_output=True, check=True)
        got = np.asarray(Image.open(io.BytesIO(run.stdout)).convert("RGB"))
        np.testing.assert_array_equal(got, want)


def _adaptive_pair(img):
    idx, pal = sixel.adaptive_indices(img)
    return sixel.encode(idx, pal), sixel.representable(pal)[idx]


# ------------------------------------------------------------------------------ kitty


def test_kitty_round_trip_in_chunks():
    img = _frame()
    data = kitty.transmit(42, img)
    keys, got = kitty.decode(data)
    assert keys["i"] == "42" and keys["f"] == "24" and keys["a"] == "T" and keys["q"] == "2"
    np.testing.assert_array_equal(got, img)
    chunks = [c for c in data.split(b"\x1b\\") if c]
    assert len(chunks) > 1
    for n, c in enumerate(chunks):
        head, _, payload = c[3:].partition(b";")
        assert len(payload) <= kitty.CHUNK
        assert (b"m=1" in head) == (n < len(chunks) - 1)


def test_kitty_transparent_cells_are_alpha_zero():
    img = np.full((4, 6, 3), 90, np.uint8)
    mask = np.zeros((4, 6), bool)
    mask[1:3, 2:4] = True
    keys, got = kitty.decode(kitty.transmit(7, img, mask))
    assert keys["f"] == "32"
    np.testing.assert_array_equal(got[..., 3] == 0, mask)
    np.testing.assert_array_equal(got[..., :3], img)


# ------------------------------------------------------------------------------ probe

# Replies recorded from real terminals (xterm 397 under Xvfb; kitty's documented replies).
XTERM_SIXEL = b"\x1b[?1;0;256S\x1b[?2;0;1000;650S\x1b[?63;1;2;4;6;9;15;16;22;28c"
XTERM_PLAIN = b"\x1b[?1;3S\x1b[?2;3S\x1b[?64;1;2;6;9;15;16;17;18;21;22;28c"
KITTY = b"\x1b_Gi=31;OK\x1b\\\x1b[6;20;10t\x1b[4;1000;1600t\x1b[?62;c"
WINSIZE = (200, 50, 1204, 654)


@pytest.mark.parametrize(
    "reply, env, winsize, want, reason",
    [
        (XTERM_SIXEL, {}, WINSIZE, "sixel", ""),
        (XTERM_PLAIN, {}, WINSIZE, "halfblock", "no sixel or kitty graphics"),
        (KITTY, {}, (160, 50, 0, 0), "kitty", ""),
        (XTERM_SIXEL, {"TMUX": "/tmp/tmux-0/default,1,0"}, WINSIZE, "halfblock", "inside tmux"),
        (XTERM_SIXEL, {"TERM": "screen-256color"}, WINSIZE, "halfblock", "inside screen"),
        (b"", {}, WINSIZE, "halfblock", "the terminal did not answer"),
        (XTERM_SIXEL, {}, (200, 50, 0, 0), "halfblock", "cell size in pixels unknown"),
        (XTERM_SIXEL.replace(b"256S", b"16S"), {}, WINSIZE, "halfblock", "only 16 colour"),
    ],
    ids=["xterm-sixel", "xterm-plain", "kitty", "tmux", "screen", "silent", "no-pixels", "16"],
)
def test_auto_chooses_from_the_replies(reply, env, winsize, want, reason):
    caps = probe.parse(reply)
    choice = probe.choose("auto", caps, env, winsize)
    assert choice.renderer == want
    assert reason in choice.reason
    assert reason in choice.label


def test_parsed_replies_and_cell_size():
    caps = probe.parse(b"noise" + XTERM_SIXEL + b"more")
    assert caps.answered and caps.sixel and caps.colour_registers == 256
    assert caps.sixel_max_wh == (1000, 650)
    assert probe.cell_pixels(caps, WINSIZE) == (6, 13)
    k = probe.parse(KITTY)
    assert k.kitty and not k.sixel and k.cell_wh == (10, 20) and k.area_wh == (1600, 1000)
    assert probe.cell_pixels(k, (160, 50, 0, 0)) == (10, 20)
    assert probe.choose("auto", caps, {}, WINSIZE).max_wh == (1000, 650)


def test_forced_renderer_is_used_and_says_so():
    plain = probe.parse(XTERM_PLAIN)
    c = probe.choose("sixel", plain, {}, WINSIZE)
    assert c.renderer == "sixel" and "does not list sixel" in c.label
    assert probe.choose("halfblock", probe.parse(XTERM_SIXEL), {}, WINSIZE).renderer == "halfblock"
    with pytest.raises(ValueError, match="expected auto, halfblock, sixel or kitty"):
        probe.choose("ascii", plain, {}, WINSIZE)


class FakeTerminal:
    """The far end of a pty: answers the probe's queries with ``reply`` after ``delay``."""

    def __init__(self, reply: bytes, delay: float) -> None:
        self.master, self.slave = pty.openpty()
        self.reply, self.delay = reply, delay
        self.seen = b""
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while b"\x1b[c" not in self.seen:
            self.seen += os.read(self.master, 4096)
        time.sleep(self.delay)
        if self.reply:
            os.write(self.master, self.reply)

    def close(self) -> None:
        os.close(self.master)
        os.close(self.slave)


@pytest.mark.parametrize(
    "reply, delay, answered",
    [(XTERM_SIXEL, 0.0, True), (KITTY, 0.05, True), (b"", 0.0, False), (XTERM_SIXEL, 0.6, False)],
    ids=["sixel", "kitty-slow-link", "no-reply", "late-reply"],
)
def test_probe_through_a_pty(reply, delay, answered):
    import termios

    term = FakeTerminal(reply, delay)
    try:
        before = termios.tcgetattr(term.slave)
        t0 = time.monotonic()
        caps = probe.probe_tty(term.slave, term.slave, timeout=0.3)
        took = time.monotonic() - t0
        assert termios.tcgetattr(term.slave) == before  # raw mode only for the probe
        assert caps.answered == answered
        assert term.seen.endswith(b"\x1b[c")  # DA1 last: the sentinel
        if answered:
            assert took < 0.3 and caps.raw == reply
        else:
            assert 0.3 <= took < 0.6
            time.sleep(0.5)
            termios.tcflush(term.slave, termios.TCIFLUSH)  # what a late reply leaves ...
            import select

            # ... is nothing the app would read as keys once it starts (flushed on time-out)
            assert not caps.sixel
            assert select.select([term.slave], [], [], 0)[0] == []
    finally:
        term.close()


# ------------------------------------------------------------------------------ layer


def _pictures(data: bytes):
    """(cell x, cell y, decoded RGB, written) of each sixel picture in the layer's bytes."""
    out = []
    for part in data.split(b"\x1b7")[1:]:
        m = part.index(b"H")
        y, x = (int(v) - 1 for v in part[2:m].split(b";"))
        rgb, written = ref_decode(part)
        assert part.endswith(b"\x1b8")  # cursor restored after every picture
        out.append((x, y, rgb, written))
    return out


def test_layer_sends_rows_and_masks_covered_cells():
    g = Graphics("sixel", (4, 6))
    img = np.random.default_rng(0).integers(0, 256, (60, 80, 3), dtype=np.uint8)
    g.show("frame", (2, 1, 20, 10), img, covered=[(15, 8, 30, 5)])
    [(x, y, rgb, written)] = _pictures(g.take())
    assert (x, y) == (2, 1)
    # Cells x 15..21, y 8..10 of the screen are under another widget: left unwritten.
    assert not written[7 * 6 :, 13 * 4 :].any() and written[: 7 * 6].all()
    np.testing.assert_array_equal(rgb[written], sixel.shown_fixed(img)[written])
    assert not g.pending
    img2 = img.copy()
    img2[20:30] = 255
    g.update_rows("frame", img2, (3, 5))
    [(x, y, rgb, written)] = _pictures(g.take())
    assert (x, y) == (2, 4) and rgb.shape[:2] == (12, 80)
    np.testing.assert_array_equal(rgb, sixel.shown_fixed(img2[18:30]))


def _kitty_id(data: bytes) -> int:
    return int(kitty.decode(data)[0]["i"])


def test_layer_kitty_keeps_pictures_by_what_they_show():
    from tuilabel.tui.graphics import KITTY_KEEP

    g = Graphics("kitty", (8, 16))
    region = (0, 0, 8, 2)
    img = np.zeros((32, 64, 3), np.uint8)
    g.show("frame", region, img, key="a")
    a = _kitty_id(g.take())
    g.show("frame", region, img + 1, key="b")
    out = g.take()
    assert out.startswith(kitty.hide(a))  # kept in the terminal, off the screen
    b = int(out.split(b"i=")[2].split(b",")[0])
    g.show("frame", region, img, key="a")  # back to the first picture: placed, not re-sent
    out = g.take()
    assert kitty.hide(b) in out and kitty.place(a) in out and b"a=T" not in out
    for n in range(KITTY_KEEP):  # more pictures than are kept: the oldest are freed
        g.show("frame", region, img + 2 + n, key=f"k{n}")
    out = g.take()
    assert kitty.delete(b) in out and kitty.delete(a) in out
    g.show("frame", region, img, key=None)  # not kept: freed when the next replaces it
    c = _kitty_id(g.take().split(b"\x1b7", 1)[1])
    g.show("frame", region, img + 1, key=None)
    assert kitty.delete(c) in g.take()
    g.show("frame", region, img, key="z")
    z = _kitty_id(g.take().split(b"\x1b7", 1)[1])
    g.forget("frame")  # the view too small for a picture: every image of it freed
    out = g.take()
    assert kitty.delete(z) in out and out.count(b"a=d,d=I") == KITTY_KEEP


def test_layer_kitty_hidden_under_dialogs():
    g = Graphics("kitty", (8, 16))
    img = np.zeros((32, 64, 3), np.uint8)
    g.show("frame", (0, 0, 8, 2), img, key="a")
    shown = _kitty_id(g.take())
    g.hide()
    assert g.take() == kitty.hide(shown)
    g.show("frame", (0, 0, 8, 2), img + 2, key="b")  # changed while hidden: nothing sent yet
    assert not g.pending
    g.unhide()
    assert b"a=T" in g.take()
    g.hide()
    g.take()
    g.unhide()
    assert b"a=p" in g.take()  # unchanged: placed again, not re-sent


def test_pixel_size_respects_the_terminals_limit():
    assert Graphics("sixel", (6, 13)).pixel_size(200, 50) == (1200, 650)
    assert Graphics("sixel", (6, 13), (1000, 600)).pixel_size(200, 50) == (1000, 600)


# ------------------------------------------------------------------------------ labeler


def _app(render: str, tmp_path):
    from tui_helpers import SAMPLE

    from tuilabel.tui.app import make_app
    from tuilabel.tui.probe import Choice

    video = tmp_path / "trail.mp4"
    shutil.copy(SAMPLE / "trail.mp4", video)
    app = make_app(video, "pilot", render=Choice(render, "", (8, 16)))
    app.session.settings.fine_palette_seconds = 0  # the fixed palette only: exact colours
    sent: list[bytes] = []  # everything the app takes from the layer to write
    take = app.graphics.take

    def recording_take() -> bytes:
        data = take()
        sent.append(data)
        return data

    app.graphics.take = recording_take

    def since() -> bytes:
        data = b"".join(sent) + take()
        sent.clear()
        return data

    return app, since


def test_labeler_sends_the_frame_as_a_sixel_picture(tmp_path):
    import asyncio

    from tuilabel.tui.overlay import CURSOR

    app, sent = _app("sixel", tmp_path)
    red = tuple(sixel.shown_fixed(np.array([[CURSOR]], np.uint8))[0, 0])

    async def run():
        async with app.run_test(size=(120, 40)) as pilot:
            await pilot.pause()
            view = app.screen.view
            r = view.region
            pics = _pictures(sent())
            frame = [p for p in pics if (p[0], p[1]) == (r.x, r.y)]
            assert frame, "no picture at the frame view's cell"
            x, y, rgb, written = frame[0]
            assert rgb.shape[:2] == (r.height * 16, r.width * 8)  # the terminal's pixels
            # A changing picture this big goes as a preview of coarser pixels: what was sent
            # is the picture at that scale...
            scale = app.graphics.preview_scale("frame")
            assert scale is not None and scale != (1, 1)
            shown = sixel.representable(sixel.shown_preview(view._picture, scale))
            assert written.all() and (rgb == shown).all()
            # ... and once still, at full resolution (the fine palette is off here).
            await pilot.pause(PREVIEW_STILL_SECONDS + 0.3)
            frame += [p for p in _pictures(sent()) if (p[0], p[1]) == (r.x, r.y)]
            assert len(frame) >= 2, "the still frame was not sent again"
            x, y, rgb, written = frame[-1]
            assert written.all()
            np.testing.assert_array_equal(rgb, sixel.shown_fixed(view._picture))
            cx, cy = np.round(view.fit().to_view(app.session.cursor)).astype(int)
            assert tuple(rgb[cy, cx]) == red
            await pilot.press("l")
            await pilot.pause()
            moved = _pictures(sent())
            rows = [p for p in moved if p[0] == r.x]
            assert rows and all(p[2].shape[0] < 4 * 16 for p in rows)  # only the cursor's rows
            x2, y2, part, _ = rows[-1]
            cx2, cy2 = np.round(view.fit().to_view(app.session.cursor)).astype(int)
            assert cx2 > cx
            assert tuple(part[cy2 - (y2 - r.y) * 16, cx2]) == red
            await pilot.press("question_mark")
            await pilot.pause()
            app._pictures_after(None)  # what the help screen's first update does
            assert app.graphics.hidden and not app.graphics.pending
            # The renderer is the status bar's least needed field: shown where it fits.
            await pilot.press("escape")
            await pilot.resize_terminal(200, 40)
            await pilot.pause()
            assert "sixel" in app.screen.query_one("#status").render_line(0).text

    asyncio.run(run())


def test_sixel_loupe_gets_the_finer_palette_when_still(tmp_path):
    """Sixel, still for fine_palette_seconds: the frame and then the loupe are sent again
    in their own palettes (colours off the fixed 6x6x6 grid); while moving, the loupe uses
    the fixed palette, as the frame does."""
    import asyncio

    from tuilabel.tui.widgets import Loupe

    app, sent = _app("sixel", tmp_path)
    # Still for an hour first: the pictures of a move are the moving ones however long the
    # start, the key and the pause take (in CI at 31a299b a loupe in the fine palette came
    # among them: the start-up's half second ran out before the move was drawn).
    app.session.settings.fine_palette_seconds = 3600
    grid = {int(v) for v in sixel.shown_fixed(np.arange(256, dtype=np.uint8)[None, :, None]
                                              .repeat(3, axis=2))[0, :, 0]}  # fmt: skip

    def off_grid(rgb: np.ndarray) -> bool:
        return bool(set(np.unique(rgb).tolist()) - grid)

    async def run():
        async with app.run_test(size=(120, 40)) as pilot:
            await pilot.pause()
            sent()  # start-up's pictures
            await pilot.press("l")
            await pilot.pause()
            r = app.screen.query_one(Loupe).region
            moving = [p for p in _pictures(sent()) if (p[0], p[1]) == (r.x, r.y)]
            assert moving and not any(off_grid(p[2]) for p in moving)
            app.session.settings.fine_palette_seconds = 0.5
            await pilot.press("h")  # a move that waits half a second for the still ones
            still = []
            for _ in range(40):  # still for 0.5 s, then the frame's and the loupe's encodes
                await pilot.pause(0.25)
                still += [p for p in _pictures(sent()) if (p[0], p[1]) == (r.x, r.y)]
                if still and off_grid(still[-1][2]):
                    break
            assert still and off_grid(still[-1][2])

    asyncio.run(run())


def test_labeler_kitty_frames_by_id(tmp_path):
    import asyncio

    app, sent = _app("kitty", tmp_path)

    async def run():
        async with app.run_test(size=(120, 40)) as pilot:
            await pilot.pause()
            first = sent()
            ids = {int(kv.split(b"=")[1]) for kv in first.split(b",") if kv.startswith(b"i=")}
            assert ids
            await pilot.press("full_stop")
            await pilot.pause()
            second = sent()
            assert b"a=T" in second  # the next frame sent
            await pilot.press("comma")
            await pilot.pause()
            back = sent()
            # Frame 0 again: its picture is still in the terminal, placed by its id.
            assert any(kitty.place(i) in back for i in ids)

    asyncio.run(run())


# ------------------------------------------------------------------------------ direct cells


def _xterm_palette() -> np.ndarray:
    from tuilabel.tui.halfblock import CUBE

    cube = np.array([(r, g, b) for r in CUBE for g in CUBE for b in CUBE])
    greys = np.array([(8 + 10 * i,) * 3 for i in range(24)])
    return np.concatenate([cube, greys])  # indices 16..255


def test_xterm256_is_the_nearest_colour():
    from tuilabel.tui.halfblock import xterm256

    rgb = np.random.default_rng(5).integers(0, 256, (4000, 3), dtype=np.uint8)
    pal = _xterm_palette().astype(int)
    d = ((rgb[:, None, :].astype(int) - pal[None]) ** 2).sum(-1)  # brute force
    got = xterm256(rgb) - 16
    np.testing.assert_array_equal(d[np.arange(len(rgb)), got], d.min(axis=1))


@pytest.mark.parametrize("colours", ["truecolor", "256"])
def test_ansi_cells_read_back(colours):
    """Rows of escape codes, parsed back cell by cell, give each cell's two colours; skipped
    cells are stepped over, not written."""
    import re

    from tuilabel.tui.halfblock import HALF, AnsiCells

    rng = np.random.default_rng(2)
    img = rng.integers(0, 4, (10, 30, 3), dtype=np.uint8) * 80  # runs and changes
    img[:, 10:14] = 200
    cells = AnsiCells(colours)
    keys = cells.keys(img)
    skip = np.zeros(keys.shape, bool)
    skip[2, 5:9] = True
    for y, text in enumerate(cells.rows(keys, skip)):
        fg = bg = None
        x = 0
        for m in re.finditer(r"\x1b\[([0-9;]*)([mC])|(.)", text):
            if m.group(3):
                assert m.group(3) == HALF and not skip[y, x]
                top, bottom = keys[y, x] >> 24, keys[y, x] & 0xFFFFFF
                assert (fg, bg) == (cells._code(top, 38), cells._code(bottom, 48))
                x += 1
                continue
            if m.group(2) == "C":
                n = int(m.group(1))
                assert skip[y, x : x + n].all()
                x += n
                continue
            p = m.group(1)
            if p == "0":
                fg = bg = None
                continue
            for part in re.findall(r"(38|48);(5;\d+|2;\d+;\d+;\d+)", p):
                if part[0] == "38":
                    fg = f"38;{part[1]}"
                else:
                    bg = f"48;{part[1]}"
        assert x == keys.shape[1]


def test_playback_skips_frames_while_the_terminal_is_behind(tmp_path, monkeypatch):
    """Each playback frame is followed by a ping; with MAX_IN_FLIGHT unanswered the next
    frame is skipped; answers (Textual's CursorPosition event) let frames go again; a terminal
    that stops answering for 2 s is not waited for."""
    from tuilabel.tui import app as app_mod

    app, _ = _app("sixel", tmp_path)
    written = []

    class Driver:
        def write(self, data):
            written.append(data)

    monkeypatch.setattr(app, "_driver", Driver())
    assert not app.terminal_behind()
    app.ask_ack()
    app._send_ping()
    assert written == []  # the terminal never answered the start-up ping: no pings
    app.on_cursor_position(None)  # the start-up answer
    for _ in range(app_mod.MAX_IN_FLIGHT):
        assert not app.terminal_behind()
        app.ask_ack()
        app._send_ping()
    assert written == [app_mod.PING] * app_mod.MAX_IN_FLIGHT
    assert app.terminal_behind()
    app.on_cursor_position(None)  # one frame shown
    assert not app.terminal_behind()
    app.ask_ack()
    app._send_ping()
    assert app.terminal_behind()
    now = app_mod.time.monotonic()
    monkeypatch.setattr(app_mod.time, "monotonic", lambda: now + 2.5)
    assert not app.terminal_behind()  # stopped answering: not waited for
