"""Exceptions raised by the firmware model."""

from __future__ import annotations


class ConfigError(ValueError):
    """A controller or scenario configuration is invalid.

    The message names the file (when there is one), the key and what is allowed,
    so a user can fix the YAML without reading a traceback.
    """
