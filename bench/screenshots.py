"""The README's screenshots, taken in real terminals under Xvfb.

    python bench/screenshots.py [--out bench/screenshots] [--width 720]

Runs the labeler on the sample clip with Alice's sample labels (frame 40, a point grabbed)
in three terminals, as the real-terminal tests do (tests/test_xterm.py, tests/test_kitty.py):
half blocks inside tmux (in xterm), sixel in xterm started as a VT340, and kitty graphics in
kitty (Mesa's software OpenGL). Keys by xdotool, screenshots by ImageMagick's ``import`` of
the terminal's window, scaled to ``--width`` pixels and reduced to 256 colours (small PNGs
to commit). Needs Xvfb, xterm, tmux, kitty, xdotool and ImageMagick (Debian packages).
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
KEYS = ["g", "4", "0", "Return", "Tab", "Tab", "Tab"]


def _display() -> tuple[str, subprocess.Popen]:
    for n in range(190, 240):
        if not Path(f"/tmp/.X11-unix/X{n}").exists():
            break
    xvfb = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    for _ in range(100):
        if Path(f"/tmp/.X11-unix/X{n}").exists():
            break
        time.sleep(0.05)
    return f":{n}", xvfb


def _terminal(kind: str, folder: Path, env: dict) -> subprocess.Popen:
    run = folder / f"run-{kind}.sh"
    render = {"tmux": "auto", "xterm": "sixel", "kitty": "kitty"}[kind]
    run.write_text(
        "#!/bin/sh\n"
        f"cd {folder}\n"
        f"exec {sys.executable} -m tuilabel label trail.mp4 --annotator demo --render {render}\n"
    )
    run.chmod(0o755)
    if kind == "kitty":
        cmd = ["kitty", "--config", "NONE", "-o", "initial_window_width=1120",
               "-o", "initial_window_height=640", "-o", "font_size=9",
               "-o", "window_padding_width=0", "-o", "background=#000000", str(run)]  # fmt: skip
    else:
        cmd = ["xterm", "-bg", "black", "-fg", "white", "-geometry", "150x42+0+0"]
        if kind == "xterm":
            cmd += ["-ti", "vt340", "-xrm", "XTerm*numColorRegisters: 256", "-e", str(run)]
        else:
            cmd += ["-e", "tmux", "-f", "/dev/null", "-L", "shots", "new-session", str(run)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _window(env: dict, kind: str) -> str:
    cls = "kitty" if kind == "kitty" else "xterm"
    for _ in range(200):
        found = subprocess.run(
            ["xdotool", "search", "--class", cls], env=env, capture_output=True, text=True
        ).stdout.split()
        if found:
            return found[-1]
        time.sleep(0.1)
    raise RuntimeError(f"no {kind} window")


def _shot(env: dict, window: str) -> np.ndarray:
    png = subprocess.run(
        ["import", "-window", window, "png:-"], env=env, capture_output=True, check=True
    ).stdout
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def _settled(env: dict, window: str, timeout: float = 30.0) -> np.ndarray:
    end, last = time.monotonic() + timeout, _shot(env, window)
    while time.monotonic() < end:
        time.sleep(0.5)
        now = _shot(env, window)
        if np.array_equal(now, last) and now.std() > 10:
            return now
        last = now
    return last


def take(kind: str, env: dict, folder: Path) -> np.ndarray:
    for old in folder.glob("trail.demo.labels.csv*"):
        old.unlink()
    shutil.copy(SAMPLE / "trail.alice.labels.csv", folder / "trail.demo.labels.csv")
    term = _terminal(kind, folder, env)
    try:
        window = _window(env, kind)
        time.sleep(4)  # the labeler's start (and, in xterm, the probe)
        _settled(env, window)
        # xterm takes no synthetic events (allowSendEvents): keys to the focused window.
        target = ["--window", window] if kind == "kitty" else []
        for key in KEYS:
            subprocess.run(["xdotool", "key", *target, key], env=env, check=True)
            time.sleep(0.15)
        time.sleep(1.0)  # sixel: the finer palette once still
        return _settled(env, window)
    finally:
        subprocess.run(["xdotool", "key", *(["--window", window] if kind == "kitty" else []), "q"],
                       env=env)  # fmt: skip
        try:
            term.wait(timeout=10)
        except subprocess.TimeoutExpired:
            term.kill()
        subprocess.run(["tmux", "-L", "shots", "kill-server"], env=env, capture_output=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "screenshots")
    ap.add_argument("--width", type=int, default=720)
    args = ap.parse_args()
    missing = [
        t for t in ("Xvfb", "xterm", "tmux", "kitty", "xdotool", "import") if not shutil.which(t)
    ]
    if missing:
        sys.exit(f"bench/screenshots.py needs {', '.join(missing)}")
    args.out.mkdir(parents=True, exist_ok=True)
    display, xvfb = _display()
    env = {**os.environ, "DISPLAY": display, "LIBGL_ALWAYS_SOFTWARE": "1"}
    for var in ("TMUX", "KITTY_WINDOW_ID"):
        env.pop(var, None)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            shutil.copy(SAMPLE / "trail.mp4", folder / "trail.mp4")
            for kind, name in (("tmux", "halfblock-tmux"), ("xterm", "sixel-xterm"),
                               ("kitty", "kitty")):  # fmt: skip
                img = Image.fromarray(take(kind, env, folder))
                h = round(img.height * args.width / img.width)
                small = img.resize((args.width, h), Image.LANCZOS).quantize(256)
                path = args.out / f"{name}.png"
                small.save(path, optimize=True)
                print(f"{path}: {args.width}x{h}, {path.stat().st_size // 1024} KiB")
    finally:
        xvfb.terminate()


if __name__ == "__main__":
    main()
