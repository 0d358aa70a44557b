"""Where a run came from: code version, package versions, hashes of the DBC and configs, host and bus.

Every run directory records it, so that campaigns and stale-doc checks can key on it.
"""

from __future__ import annotations

import hashlib
import platform
import socket
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

from hilrig.bus import BusConfig
from hilrig.paths import PACKAGE_DIR
from hilrig.protocol.codec import DBC_PATH

#: The distributions whose versions change what a run does.
PACKAGES = ("hilrig", "python-can", "cantools", "autosar-e2e", "numpy", "scipy", "pydantic", "rerun-sdk")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def code_version() -> str:
    """The git commit of the checkout (with '-dirty' when it has changes), else the package version."""
    try:
        top = PACKAGE_DIR.parent
        rev = subprocess.run(
            ["git", "-C", str(top), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(top), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return f"hilrig {_version('hilrig')}"


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def provenance(scenario: Path, controller: Path, bus: BusConfig) -> dict[str, Any]:
    return {
        "code": code_version(),
        "packages": {p: _version(p) for p in PACKAGES},
        "python": platform.python_version(),
        "dbc_sha256": sha256(DBC_PATH),
        "scenario": {"path": str(scenario), "sha256": sha256(scenario)},
        "controller": {"path": str(controller), "sha256": sha256(controller)},
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "bus": bus.model_dump(mode="json"),
    }
