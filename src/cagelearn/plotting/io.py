"""Saving figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.figure import Figure


def save_figure(fig: Figure, out: Path, dpi: int = 120, pad: float = 1.08) -> Path:
    """Tight-layout ``fig``, write it to ``out`` (parents created), close it, return ``out``."""
    fig.tight_layout(pad=pad)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
