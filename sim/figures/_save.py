"""Writing a finished matplotlib figure (one place for the folder, resolution and closing)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def save_figure(fig: Any, path: str | Path, title: str | None = None, dpi: int = 110) -> Path:
    """Title (optional), tight layout, write ``path`` (creating its folder) and close ``fig``; returns the path."""
    import matplotlib.pyplot as plt

    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
