"""Fixtures shared by the test modules."""

from pathlib import Path

import pytest
from helpers import udp_bus_config


@pytest.fixture
def udp_bus(tmp_path: Path) -> Path:
    return udp_bus_config(tmp_path)
