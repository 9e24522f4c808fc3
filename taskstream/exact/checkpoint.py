"""Checkpoints of a long clairvoyant solve (`clairvoyant_bound(checkpoint=DIR)`).

A folder holds the solve's finished stages: the forward pass's sorted keys of each
stage, and the backward pass's values of the lowest stage done (the later ones are no
longer needed). Each file is written in full, flushed to the disk and then renamed, so
a stop at any moment leaves only finished stages; a file that still cannot be read, or
does not fit its stage, is set aside with a warning and computed again. The folder
names the solve it belongs to (configuration, sequence, relaxation and the source of
the rules and the solver's numerical modules) and is refused for another, as it is
while another process solves into it (a lock held for the solve). A stage that cannot
be written (a full disk) stops the solve with one line; the stages before are kept.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import warnings
from pathlib import Path

import numpy as np

#: The source the stages depend on: the scenario's rules and the solver's numerics
#: (not this module, whose bookkeeping does not change a stage).
_SOLVER_FILES = ("_dp.py", "_successors.py", "space.py", "clairvoyant.py", "_hashing.py")


class Checkpoint:
    """A solve's folder of finished stages (module docstring)."""

    def __init__(self, folder, config, bits, relax) -> None:
        self.folder = Path(folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self._lock = open(self.folder / "solve.lock", "w")  # noqa: SIM115 (held for the solve)
            try:
                fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                self._lock.close()
                raise ValueError(
                    f"checkpoint: {self.folder} is in use by another solve still running; "
                    "allowed: wait for it to end (then run again to use its stages), or "
                    "another folder"
                ) from None
            stamp = self.folder / "solve.txt"
            what = repr((config, tuple(bits), relax, _source_digest()))
            if stamp.exists() and stamp.read_text(errors="replace") != what:
                raise ValueError(
                    f"checkpoint: {self.folder} holds the stages of another solve (another "
                    "configuration, sequence, relaxation or solver); allowed: an empty "
                    "folder or this solve's own"
                )
            if not stamp.exists():  # written whole, then renamed, like the stages
                partial = stamp.with_suffix(".partial")
                partial.write_text(what)
                os.replace(partial, stamp)
        except OSError as err:
            raise ValueError(
                f"checkpoint: got {str(folder)!r} ({err.strerror or err}); allowed: a folder "
                "that can be written"
            ) from None

    def _path(self, phase: str, t: int) -> Path:
        return self.folder / f"{phase}-{t:03d}.npy"

    def keep(self, phase: str, t: int, array: np.ndarray) -> None:
        """Keep stage t's keys ("forward") or values ("backward")."""
        partial = self.folder / f"{phase}-{t:03d}.partial.npy"
        try:
            with open(partial, "wb") as out:
                np.save(out, array)
                out.flush()
                os.fsync(out.fileno())
            os.replace(partial, self._path(phase, t))
        except OSError as err:
            partial.unlink(missing_ok=True)
            raise ValueError(
                f"checkpoint: cannot write {partial} ({err.strerror or err}); the stages "
                "done before are kept: free space, then run the same command again to "
                "resume from them"
            ) from None
        if phase == "backward" and self._path(phase, t + 1).exists():
            self._path(phase, t + 1).unlink()

    def _load(self, path: Path, shape_ok) -> np.ndarray | None:
        try:
            array = np.load(path)
        except (OSError, ValueError, EOFError) as err:
            array, why = None, f"it cannot be read ({err})"
        else:
            why = f"its shape {array.shape} does not fit its stage"
        if array is None or not shape_ok(array):
            aside = path.with_suffix(".damaged")
            os.replace(path, aside)
            warnings.warn(f"checkpoint: {path} set aside as {aside.name}: {why}; computing "
                          "that stage again", stacklevel=3)  # fmt: skip
            return None
        return array

    def forward_stages(self, horizon: int) -> list[np.ndarray]:
        """The forward stages 1, 2, ... kept, up to the first missing or damaged."""
        stages = []
        while len(stages) < horizon and self._path("forward", len(stages) + 1).exists():
            stage = self._load(
                self._path("forward", len(stages) + 1),
                lambda a: a.ndim == 1 and a.dtype == np.int64 and len(a) > 0,
            )
            if stage is None:
                break
            stages.append(stage)
        return stages

    def backward_start(self, sizes: list[int], v_last: np.ndarray) -> tuple[int, np.ndarray]:
        """(t, values of stage t): the lowest stage the backward pass kept, else the last
        stage (index len(sizes) - 1) with `v_last`. `sizes` are the stages' lengths."""
        horizon = len(sizes) - 1
        for t in range(horizon):
            if self._path("backward", t).exists():
                values = self._load(
                    self._path("backward", t),
                    lambda a, t=t: a.shape == (sizes[t], 2) and a.dtype == np.float64,
                )
                if values is not None:
                    return t, values
        return horizon, v_last


def _source_digest() -> str:
    root = Path(__file__).resolve().parents[1]
    files = sorted((root / "conveyor").rglob("*.py")) + [root / "exact" / f for f in _SOLVER_FILES]
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.read_bytes())
    return digest.hexdigest()
