"""The one plotting style every figure script shares, and ``save``.

Importing this module selects matplotlib's non-interactive Agg backend (figures are written to
files, never shown) and applies ``STYLE``. Each transfer level keeps one colour in every figure:
``"0"`` is the baseline (random initialisation), ``"1"`` ... ``"4"`` are n conv layers
transferred, ``"4+2fc"`` is the whole network (4 conv + 2 fc).
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
from matplotlib.figure import Figure  # noqa: E402

from shipcolav import paths  # noqa: E402

# Figure widths in inches: one journal column and the full page width.
WIDTH_SINGLE = 3.5
WIDTH_DOUBLE = 7.2
DPI = 150

STYLE: dict[str, object] = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "figure.titlesize": 11,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": False,
    "lines.linewidth": 1.4,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "pdf.fonttype": 42,  # embed TrueType, so text in the PDF stays text
}
plt.rcParams.update(STYLE)

# Transfer levels in the order the legends list them.
LEVELS: tuple[str, ...] = ("0", "1", "2", "3", "4", "4+2fc")
# Okabe-Ito colours (distinguishable with the common colour-vision deficiencies); baseline black.
LEVEL_COLOURS: dict[str, str] = {
    "0": "#000000",
    "1": "#E69F00",
    "2": "#56B4E9",
    "3": "#009E73",
    "4": "#0072B2",
    "4+2fc": "#D55E00",
}


def rgb(colour: tuple[int, int, int]) -> tuple[float, float, float]:
    """A ``config`` colour (0-255 per channel, as pygame draws it) as matplotlib's 0-1 triple."""
    return (colour[0] / 255, colour[1] / 255, colour[2] / 255)


def level_colour(level: str | int) -> str:
    """The fixed colour of a transfer level (``0`` or ``"0"`` is the baseline)."""
    return LEVEL_COLOURS[str(level)]


def save(fig: Figure, name: str, out_dir: Path | None = None) -> list[Path]:
    """Write ``fig`` as ``{out_dir}/{name}.png`` (150 dpi) and ``.pdf``, then close it.

    Each file is written to a temporary name beside its target and moved into place with
    ``os.replace``, so a reader never sees a half-written figure. ``out_dir`` defaults to
    ``paths.FIGURES`` and is created if missing. Returns the two paths written.
    """
    out_dir = paths.FIGURES if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in ("png", "pdf"):
        target = out_dir / f"{name}.{fmt}"
        tmp = out_dir / f".{name}.{fmt}.{os.getpid()}.tmp"
        # No creation date in the PDF, so regenerating an unchanged figure gives the same bytes.
        metadata = {"CreationDate": None} if fmt == "pdf" else None
        try:
            fig.savefig(tmp, format=fmt, dpi=DPI, metadata=metadata)
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        written.append(target)
    plt.close(fig)
    return written
