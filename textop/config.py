"""The one config mechanism: typed dataclasses, a preset registry per component, and a strict ``from_dict``
that rebuilds nested dataclasses and names any key it does not know (a stale or mistyped config fails loudly
instead of being half-applied). ``--set KEY=VALUE`` overrides are textop.overrides."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable

from textop.errors import TextopError


class ConfigError(TextopError, ValueError):
    pass


def _dataclass_in(hint):
    """The dataclass a field holds (directly or as ``X | None``), else None."""
    if dataclasses.is_dataclass(hint):
        return hint
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        found = [a for a in typing.get_args(hint) if dataclasses.is_dataclass(a)]
        return found[0] if len(found) == 1 else None
    return None


def _is_tuple(hint) -> bool:
    if typing.get_origin(hint) is tuple or hint is tuple:
        return True
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return any(_is_tuple(a) for a in typing.get_args(hint))
    return False


def from_dict(cls, data: dict, where: str = ""):
    """``cls(**data)`` recursively; lists become tuples where the field is a tuple; unknown keys raise."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"unknown {cls.__name__} field(s) {', '.join(where + k for k in unknown)}; "
                          f"known: {', '.join(sorted(names))}")  # fmt: skip
    kwargs = {}
    for key, value in data.items():
        sub = _dataclass_in(hints[key])
        if sub is not None and isinstance(value, dict):
            value = from_dict(sub, value, f"{where}{key}.")
        elif isinstance(value, list) and _is_tuple(hints[key]):
            value = tuple(value)
        kwargs[key] = value
    return cls(**kwargs)


class Presets:
    """Named config factories of one component: ``PRESETS.get("cpu")`` is a fresh config each call."""

    def __init__(self, component: str, **factories: Callable):
        self.component, self._factories = component, factories

    def __contains__(self, name: str) -> bool:
        return name in self._factories

    def __iter__(self):
        return iter(self._factories)

    def names(self) -> list[str]:
        return list(self._factories)

    def get(self, name: str):
        if name not in self._factories:
            raise ConfigError(f"unknown {self.component} preset {name!r}; choose from {', '.join(self._factories)}")
        return self._factories[name]()
