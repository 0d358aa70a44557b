"""Controllers by name, and :func:`load_controller`.

Like python-can's interface registry: a name maps to a module and class, imported
only when asked for.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from firmware_model.config import apply_overrides, load_yaml, validate
from firmware_model.controller import Controller
from firmware_model.errors import ConfigError

CONTROLLERS: dict[str, tuple[str, str]] = {
    "enhanced_mfac": ("firmware_model.observer_mfac", "EnhancedMFAC"),
    "baseline_mfac": ("firmware_model.observer_mfac", "BaselineMFAC"),
    "cfdl_mfac": ("firmware_model.cfdl_mfac", "CFDLMFAC"),
    "pid": ("firmware_model.pid", "PID"),
}


def controller_class(name: str) -> type[Controller]:
    """The controller class registered as *name*."""
    try:
        module_name, class_name = CONTROLLERS[name]
    except KeyError:
        raise ConfigError(f"unknown controller type {name!r}; known types: {', '.join(sorted(CONTROLLERS))}") from None
    cls: type[Controller] = getattr(importlib.import_module(module_name), class_name)
    return cls


def load_controller(config: str | Path | Mapping[str, Any], overrides: Mapping[str, Any] | None = None) -> Controller:
    """Build a controller from a YAML file path or a mapping with a ``type`` key.

    *overrides* are set over the keys first (for example a scenario's ``sample_time``);
    a dotted key sets a nested one (``output.c``).
    """
    source: str | Path | None = None
    if isinstance(config, (str, Path)):
        source = config
        data = load_yaml(config)
    elif isinstance(config, Mapping):
        data = dict(config)
    else:
        raise ConfigError(f"load_controller takes a path or a mapping, got {type(config).__name__}")
    if overrides:
        data = apply_overrides(data, overrides)
    where = f"{source}: " if source is not None else ""
    if "type" not in data:
        raise ConfigError(f"{where}missing required key 'type'; known types: {', '.join(sorted(CONTROLLERS))}")
    try:
        cls = controller_class(str(data["type"]))
    except ConfigError as exc:
        raise ConfigError(f"{where}key 'type': {exc}") from None
    cfg = validate(cls.config_class, data, source)
    return cls(cfg)
