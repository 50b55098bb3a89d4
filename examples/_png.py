"""PNG writing for the examples: a 64-colour palette keeps the committed pictures small."""

import io
from pathlib import Path

from PIL import Image

PALETTE_COLORS = 64


def save_png(fig, path: Path, dpi: int = 72) -> Path:
    """Render ``fig`` at ``dpi`` and write it to ``path`` as a palette PNG."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    buf.seek(0)
    Image.open(buf).convert("RGB").quantize(colors=PALETTE_COLORS).save(path, optimize=True)
    return path
