"""Where the datasets that ship with the repository live."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
SHIPPED_ROOT = REPO_ROOT / "data"
SHIPPED_DATASETS: dict[str, Path] = {
    "pc_band": SHIPPED_ROOT / "pc_band",
    "pc_general": SHIPPED_ROOT / "pc_general",
}
