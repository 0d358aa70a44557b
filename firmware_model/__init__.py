"""Firmware model: the yaw controllers, written as firmware would be.

Deterministic, fixed-step, no I/O and no wall clock. Nothing here imports ``hilrig``.

The controllers and their registry are imported on first use (PEP 562): a process that
needs only ``firmware_model.errors`` (hilrig's command line, its stall sentinel) does not
pay for numpy and pydantic, about 0.5 s here and 10 s or more under emulation.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from firmware_model.errors import ConfigError

if TYPE_CHECKING:
    from firmware_model.controller import INTERNAL_KEYS, Controller, ControllerConfig
    from firmware_model.registry import CONTROLLERS, controller_class, load_controller

#: Each public name and the module it lives in.
_LAZY = {
    "INTERNAL_KEYS": "firmware_model.controller",
    "Controller": "firmware_model.controller",
    "ControllerConfig": "firmware_model.controller",
    "CONTROLLERS": "firmware_model.registry",
    "controller_class": "firmware_model.registry",
    "load_controller": "firmware_model.registry",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'firmware_model' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


__all__ = [
    "CONTROLLERS",
    "INTERNAL_KEYS",
    "ConfigError",
    "Controller",
    "ControllerConfig",
    "controller_class",
    "load_controller",
]
