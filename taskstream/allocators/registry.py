"""Allocators by name, so that the CLI and experiment files can name them.

`make_allocator("heuristic", model, seed=1, rest_threshold=3)` builds a registered
allocator; a name of the form "package.module:Class" imports a user's own class,
which is called as Class(model, seed=seed, **options). `preset="boxpusher"` starts
from the options in the factory's `PRESETS` mapping (the paper's published code),
which the options given override.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable

from ..conveyor import ConveyorModel
from ..conveyor.team import require_pair

_REGISTRY: dict[str, Callable] = {}


def register(name: str, factory: Callable) -> None:
    """Make `factory(model, seed=None, **options)` reachable as `name`."""
    _REGISTRY[name] = factory


def registered_names() -> tuple[str, ...]:
    return tuple(sorted(_REGISTRY))


def _resolve(name: str) -> Callable:
    if name in _REGISTRY:
        return _REGISTRY[name]
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            raise ValueError(f"allocator: cannot import module {module_name!r} ({err})") from None
        if not hasattr(module, attr):
            raise ValueError(f"allocator: module {module_name!r} has no {attr!r}")
        return getattr(module, attr)
    raise ValueError(
        f"allocator: unknown name {name!r}; allowed: {', '.join(registered_names())}, "
        "or an import path 'package.module:Class'"
    )


def allocator_options(name: str) -> dict[str, object]:
    """The keyword options an allocator accepts, with their defaults."""
    factory = _resolve(name)
    target = factory.__init__ if inspect.isclass(factory) else factory
    return {
        p.name: p.default
        for p in inspect.signature(target).parameters.values()
        if p.kind is p.KEYWORD_ONLY and not (p.name == "prior" and allocator_observes(name))
    }


def allocator_observes(name: str) -> bool:
    """Whether the allocator plans for a hidden human: it is built with `prior=` and acts
    on observations (`base.ObservingAllocator`)."""
    return bool(getattr(_resolve(name), "observes", False))


def allocator_plays_teams(name: str) -> bool:
    """Whether the allocator plays a team (`teams = True`); a user's own class that does
    not say is given the team and answers for itself."""
    return bool(getattr(_resolve(name), "teams", True))


def _check_team(name: str, model: ConveyorModel) -> None:
    if model.config.has_team_block and not allocator_plays_teams(name):
        playing = [n for n in registered_names() if allocator_plays_teams(n)]
        try:
            require_pair(model.config, f"allocator {name!r}")
        except ValueError as error:
            raise ValueError(
                f"{error}; the allocators that play a team: {', '.join(playing)}"
            ) from None


def allocator_option_help(name: str) -> dict[str, str]:
    """One line of help per option, from the class's `OPTION_HELP` mapping if it has one."""
    return dict(getattr(_resolve(name), "OPTION_HELP", {}))


def allocator_presets(name: str) -> dict[str, dict]:
    """The allocator's presets: "spec" (its defaults) and those of its `PRESETS` mapping."""
    return {"spec": {}, **getattr(_resolve(name), "PRESETS", {})}


def make_allocator(
    name: str,
    model: ConveyorModel,
    seed: int | None = None,
    *,
    preset: str | None = None,
    prior=None,
    **options,
):
    """Build allocator `name` for `model`; an unknown option is a ValueError naming it.

    `preset`: start from the options of a named preset ("spec", "boxpusher"). `prior`:
    the hidden human's types (`hidden.TraitPrior`), which an allocator that observes
    needs and any other refuses (it would see the full state)."""
    _check_team(name, model)
    factory, options = _checked(name, preset, prior, options)
    if allocator_observes(name):
        return factory(model, seed=seed, prior=prior, **options)
    return factory(model, seed=seed, **options)


def check_allocator(
    name: str, model: ConveyorModel, *, preset: str | None = None, prior=None, **options
) -> None:
    """Raise what `make_allocator` would, without its cost where the allocator says how:
    a class with a `check(model, **options)` classmethod (one that learns or solves when
    built) is checked by it; any other is built."""
    _check_team(name, model)
    factory, checked = _checked(name, preset, prior, options)
    if callable(getattr(factory, "check", None)):
        factory.check(model, **checked)
    else:
        make_allocator(name, model, seed=0, preset=preset, prior=prior, **options)


def _checked(name: str, preset: str | None, prior, options: dict) -> tuple[Callable, dict]:
    """The factory of `name` and its options with the preset's under them; the checks
    of names, presets, options and the prior that every allocator shares."""
    factory = _resolve(name)
    if preset is not None:
        presets = allocator_presets(name)
        if preset not in presets:
            raise ValueError(
                f"preset: got {preset!r}; allowed for allocator {name!r}: "
                f"{', '.join(repr(k) for k in presets)}"
            )
        options = {**presets[preset], **options}
    allowed = allocator_options(name)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        listed = ", ".join(allowed) if allowed else "none"
        raise ValueError(
            f"allocator {name!r}: unknown option(s) {', '.join(unknown)}; allowed: {listed}"
        )
    if allocator_observes(name):
        if prior is None:
            raise ValueError(
                f"allocator {name!r}: plans for a hidden human and needs its prior; allowed: "
                "a scenario with hidden = {...} (docs/hidden-human.md)"
            )
    elif prior is not None:
        raise ValueError(
            f"allocator {name!r}: sees the full state, so it takes no prior (in a hidden-human "
            "trial it is an oracle)"
        )
    return factory, options
