"""Gymnasium and PettingZoo environments over the conveyor scenario.

`import taskstream.envs` registers "taskstream/Conveyor-v0", with the human's
traits hidden "taskstream/ConveyorHidden-v0", and for any team (docs/teams.md)
"taskstream/TeamConveyor-v0" with Gymnasium, so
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
HIDDEN_ENV_ID = "taskstream/ConveyorHidden-v0"
TEAM_ENV_ID = "taskstream/TeamConveyor-v0"
_ENTRY_POINTS = {
    ENV_ID: "taskstream.envs.gym_env:ConveyorEnv",
    HIDDEN_ENV_ID: "taskstream.envs.hidden_gym_env:ConveyorHiddenEnv",
    TEAM_ENV_ID: "taskstream.envs.team_gym_env:TeamConveyorEnv",
}

_LAZY = {
    "ConveyorEnv": (".gym_env", "gym"),
    "ConveyorParallelEnv": (".parallel_env", "pettingzoo"),
    "ConveyorHiddenEnv": (".hidden_gym_env", "gym"),
    "ConveyorHiddenParallelEnv": (".hidden_parallel_env", "pettingzoo"),
    "TeamConveyorEnv": (".team_gym_env", "gym"),
    "TeamConveyorParallelEnv": (".team_parallel_env", "pettingzoo"),
}

__all__ = [
    "ENV_ID",
    "HIDDEN_ENV_ID",
    "TEAM_ENV_ID",
    "ConveyorEnv",
    "ConveyorHiddenEnv",
    "ConveyorHiddenParallelEnv",
    "ConveyorParallelEnv",
    "TeamConveyorEnv",
    "TeamConveyorParallelEnv",
    "register",
]


def register() -> None:
    """Register ENV_ID, HIDDEN_ENV_ID and TEAM_ENV_ID with Gymnasium (done on import; again
    is harmless)."""
    import gymnasium

    for env_id, entry_point in _ENTRY_POINTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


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
