"""Where the project's bundled files live."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from firmware_model.errors import ConfigError

PACKAGE_DIR = Path(__file__).resolve().parent
PROJECT_DIR = PACKAGE_DIR.parent  # the checkout; an installed wheel has none
#: The bundled configs ship as package data; `configs/` in the checkout links here.
CONFIG_DIR = PACKAGE_DIR / "configs"


def resolve_config(kind: str, spec: str | Path, candidates: Sequence[Path] = ()) -> Path:
    """A config given as a YAML path, or by name: one of the bundled configs/<kind>/.

    *candidates*: other places to look first (a scenario's own directory, say). What is
    not found is an error that lists the bundled names.
    """
    p = Path(spec)
    folder = CONFIG_DIR / kind
    for c in (p, *candidates):
        if c.is_file():
            return c
    if str(spec).endswith((".yaml", ".yml")):
        return p  # a path, not a name: reading it says what is wrong
    if (bundled := folder / f"{spec}.yaml").is_file():
        return bundled
    known = sorted(q.stem for q in folder.glob("*.yaml"))
    raise ConfigError(f"{kind.rstrip('s')} {str(spec)!r} not found: give a YAML path or one of: {', '.join(known)}")
