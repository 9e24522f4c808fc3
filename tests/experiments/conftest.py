"""Fixtures of the experiment tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from exp_helpers import SMALL


@pytest.fixture
def small_file(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path
