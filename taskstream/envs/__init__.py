"""Gymnasium and PettingZoo environments over the conveyor scenario.

`import taskstream.envs` registers "taskstream/Conveyor-v0" with Gymnasium, so
`gymnasium.make("taskstream/Conveyor-v0", n=9)` works after it; without the
import, `gymnasium.make("taskstream.envs:taskstream/Conveyor-v0")` imports this
module itself. (Gymnasium 1.x no longer reads plugin entry points, so there is
no import-free registration.) The env classes load lazily, so this module can
be imported when only one of gymnasium / pettingzoo is installed; a missing one
is an ImportError naming the extra to install.
"""

from __future__ import annotations

import contextlib
import importlib

ENV_ID = "taskstream/Conveyor-v0"

_LAZY = {
    "ConveyorEnv": (".gym_env", "gym"),
    "ConveyorParallelEnv": (".parallel_env", "pettingzoo"),
}

__all__ = ["ENV_ID", "ConveyorEnv", "ConveyorParallelEnv", "register"]


def register() -> None:
    """Register ENV_ID with Gymnasium (done on import; again is harmless)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="taskstream.envs.gym_env:ConveyorEnv")


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module_name, extra = _LAZY[name]
    try:
        module = importlib.import_module(module_name, __name__)
    except ModuleNotFoundError as err:
        raise ImportError(
            f"taskstream.envs.{name} needs {err.name}: pip install 'taskstream[{extra}]'"
        ) from err
    return getattr(module, name)


with contextlib.suppress(ModuleNotFoundError):  # gymnasium is an optional extra
    register()
