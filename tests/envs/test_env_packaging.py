"""The envs are optional: the core imports without them, and the examples run."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run(code: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT
    )


def test_the_core_does_not_import_gymnasium_or_pettingzoo():
    result = _run(
        "import sys, taskstream, taskstream.episode; "
        "print(sorted(m for m in ('gymnasium', 'pettingzoo') if m in sys.modules))"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_without_gymnasium_the_envs_module_imports_and_names_the_extra():
    result = _run(
        "import sys; sys.modules['gymnasium'] = None; sys.modules['pettingzoo'] = None\n"
        "import taskstream.envs\n"
        "try:\n    taskstream.envs.ConveyorParallelEnv\n"
        "except ImportError as err:\n    print(err)\n"
    )
    assert result.returncode == 0, result.stderr
    assert "pip install 'taskstream[pettingzoo]'" in result.stdout


def test_gymnasium_make_with_the_module_prefix_needs_no_import():
    pytest.importorskip("gymnasium")
    result = _run(
        "import gymnasium as gym\n"
        "env = gym.make('taskstream.envs:taskstream/Conveyor-v0', n=3)\n"
        "print(env.unwrapped.config.n)"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "3"


@pytest.mark.parametrize(
    ("script", "needs", "args", "expect"),
    [
        ("gym_allocator.py", "gymnasium", ["--episodes", "2", "--horizon", "3"], "mean total"),
        (
            "gym_allocator.py",
            "gymnasium",
            ["--allocator", "random", "--episodes", "1", "--horizon", "2", "--render"],
            "t=2",
        ),
        ("pettingzoo_loop.py", "pettingzoo", ["--horizon", "3", "--render"], "in 3 steps"),
    ],
)
def test_examples_run(script, needs, args, expect):
    pytest.importorskip(needs)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    result = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    assert expect in result.stdout
