"""Figures for the batch tools (matplotlib, headless), written atomically."""

from __future__ import annotations

from pathlib import Path


def new_axes():
    """A (figure, axes) pair on the headless Agg backend, in the reports' size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(6.4, 4.0), dpi=120)


def save_figure(fig, path: Path) -> None:
    """Save ``fig`` as a PNG at ``path`` (temp file, then rename) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)
