"""Writing the tools' figures: PNGs small enough to commit (``make figures``, docs/figures/)."""

from __future__ import annotations

import io
from pathlib import Path

DPI = 100
"""Resolution of the committed figures, dots per inch."""


def save_png(fig: object, path: Path | str, dpi: int = DPI) -> None:
    """Write a matplotlib figure as a PNG with a palette of 256 colours.

    Plots of many translucent, antialiased lines take 300-400 kB as true-colour PNGs; the
    palette (Pillow's median cut, which matplotlib already depends on) takes about a third of
    that with no visible change at this resolution.
    """
    from PIL import Image

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    buffer.seek(0)
    with Image.open(buffer) as image:
        image.convert("RGB").quantize(colors=256).save(path, format="PNG", optimize=True)
