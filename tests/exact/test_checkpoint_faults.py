"""Faults of the bound's checkpoint folder: one line each, and the stages before kept."""

from __future__ import annotations

import errno

import numpy as np
import pytest

from taskstream.cli import main
from taskstream.conveyor import ConveyorConfig
from taskstream.exact import checkpoint
from taskstream.exact.checkpoint import Checkpoint

CONFIG = ConveyorConfig(n=2, horizon=8)


def test_a_folder_another_solve_is_using_is_refused(tmp_path, capsys):
    folder = tmp_path / "bound"
    held = Checkpoint(folder, CONFIG, (1, 0, 1), None)
    with pytest.raises(ValueError, match="in use by another solve still running"):
        Checkpoint(folder, CONFIG, (1, 0, 1), None)
    assert main(["optimal", "--n", "2", "--horizon", "8", "--checkpoint", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("taskstream optimal: error: checkpoint: ") and "\n" not in err
    del held  # its lock goes with it
    Checkpoint(folder, CONFIG, (1, 0, 1), None)


def test_a_full_disk_stops_the_solve_in_one_line_keeping_the_stages_before(tmp_path, monkeypatch):
    folder = tmp_path / "bound"
    saved = Checkpoint(folder, CONFIG, (1, 0, 1), None)
    saved.keep("forward", 1, np.arange(3, dtype=np.int64))

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(checkpoint.np, "save", full)
    with pytest.raises(ValueError) as caught:
        saved.keep("forward", 2, np.arange(5, dtype=np.int64))
    said = str(caught.value)
    assert "forward-002.partial.npy (No space left on device)" in said and "\n" not in said
    assert "stages done before are kept" in said and "run the same command again" in said
    assert sorted(p.name for p in folder.iterdir()) == [
        "forward-001.npy", "solve.lock", "solve.txt"
    ]  # fmt: skip
