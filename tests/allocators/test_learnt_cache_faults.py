"""Faults of the learnt-value cache: a one-line warning, and learning goes on without it.

The cache is a shortcut: a damaged or foreign kept table is set aside and learnt again,
a table that cannot be kept (a full disk, no folder) is learnt again by the next
process. Learning itself is replaced by a stand-in here: these tests are about files.
"""

from __future__ import annotations

import errno

import numpy as np
import pytest

from taskstream.allocators.lookahead import learning
from taskstream.allocators.rules.choice import planning_rule
from taskstream.conveyor import ConveyorConfig

CONFIG = ConveyorConfig(n=3, horizon=10)
RULE = planning_rule(10)
SETTINGS = (1, 50, 0.3, 0)
TABLE = (np.array([-1, 7]), np.array([0.0, 2.5]), np.array([0, 1]))


@pytest.fixture
def stand_in(own_learnt_tables, monkeypatch):
    """Learning replaced by TABLE; how often it was asked."""
    calls = []

    def learn(*args, **kwargs):
        calls.append(args)
        return TABLE

    monkeypatch.setattr(learning, "learn_values", learn)
    return calls


def _same(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def _warned(caught) -> str:
    (text,) = [str(w.message) for w in caught if "learnt values" in str(w.message)]
    assert "\n" not in text
    return text


@pytest.mark.parametrize(
    "damage",
    [
        lambda path: path.write_bytes(b"half a zip file"),
        lambda path: np.savez(path, keys=np.array([0.5]), values=np.array([1]), offsets=[0]),
        lambda path: np.savez(path, something=np.arange(3)),
    ],
    ids=["truncated", "foreign arrays", "other names"],
)
def test_a_damaged_kept_table_is_set_aside_and_learnt_again(stand_in, damage):
    path = learning._kept_path(CONFIG, RULE, SETTINGS)
    damage(path)
    with pytest.warns(UserWarning) as caught:
        table = learning.learnt_values(CONFIG, RULE, SETTINGS)
    text = _warned(caught)
    assert f"{path} cannot be read" in text and "set aside as" in text
    assert _same(table, TABLE) and len(stand_in) == 1
    assert path.with_suffix(".damaged").exists()
    learning.learnt_values.cache_clear()
    assert _same(learning.learnt_values(CONFIG, RULE, SETTINGS), TABLE)
    assert len(stand_in) == 1  # kept again, and read


def test_a_full_disk_keeps_nothing_and_learning_goes_on(stand_in, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(learning.np, "savez", full)
    with pytest.warns(UserWarning) as caught:
        table = learning.learnt_values(CONFIG, RULE, SETTINGS)
    text = _warned(caught)
    assert "cannot keep them in" in text and "No space left on device" in text
    assert "TASKSTREAM_CACHE" in text and _same(table, TABLE)
    path = learning._kept_path(CONFIG, RULE, SETTINGS)
    assert not path.exists() and not path.with_suffix(".partial.npz").exists()


def test_a_cache_folder_that_cannot_be_made_is_warned_of(stand_in, tmp_path, monkeypatch):
    wall = tmp_path / "a-file"
    wall.write_text("")
    monkeypatch.setenv("TASKSTREAM_CACHE", str(wall / "cache"))
    with pytest.warns(UserWarning) as caught:
        table = learning.learnt_values(CONFIG, RULE, SETTINGS)
    assert "cannot keep them in" in _warned(caught) and _same(table, TABLE)
