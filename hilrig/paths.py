"""Where the project's bundled files live."""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
PROJECT_DIR = PACKAGE_DIR.parent  # the checkout; an installed wheel has none
#: The bundled configs ship as package data; `configs/` in the checkout links here.
CONFIG_DIR = PACKAGE_DIR / "configs"
