"""Firmware model: the yaw controllers, written as firmware would be.

Deterministic, fixed-step, no I/O and no wall clock. Nothing here imports ``hilrig``.
"""

from firmware_model.controller import INTERNAL_KEYS, Controller, ControllerConfig
from firmware_model.errors import ConfigError
from firmware_model.registry import CONTROLLERS, controller_class, load_controller

__all__ = [
    "CONTROLLERS",
    "INTERNAL_KEYS",
    "ConfigError",
    "Controller",
    "ControllerConfig",
    "controller_class",
    "load_controller",
]
