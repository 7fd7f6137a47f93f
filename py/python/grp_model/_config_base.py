"""The machinery of the config classes (hand-written; the classes are generated into
:mod:`grp_model._config` from the Rust structs' JSON Schemas by ``py/generate_config.py``).

Each class holds the complete JSON object of its Rust struct: build it from keyword arguments
(missing fields take the crates' documented defaults), from a dict (:meth:`from_dict`) or JSON
(:meth:`from_json`); unknown keys, wrong types and out-of-range values raise
:class:`~grp_model.ConfigError` naming the field. Objects are immutable: derive a changed copy
with :meth:`replace`. They compare by value, print as their constructor call and pickle through
their JSON. Defaults, types and validation all live in the Rust crates.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from typing import Any, ClassVar, TypeVar

from . import _grp_model as _native
from ._errors import ConfigError

__all__ = ["DEFAULT", "ConfigError"]

_C = TypeVar("_C", bound="_Config")


class _Default:
    """The marker of an argument left out: the field takes the crate's default."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "DEFAULT"

    def __reduce__(self) -> str:
        return "DEFAULT"


#: Default value of every config argument: "use the Rust crate's default" (documented per
#: field). Defaults are defined once, in the crates.
DEFAULT: Any = _Default()


def _encode(owner: str, name: str, value: Any) -> Any:
    """A JSON-compatible copy of `value`, refusing NaN and objects JSON cannot hold."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, _Config):
        return value.to_dict()
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        v = float(value)
        if not math.isfinite(v):
            raise ConfigError(f"{owner}: field `{name}` = {v} must be a finite number")
        return v
    if isinstance(value, (list, tuple)):
        return [_encode(owner, name, v) for v in value]
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # numpy arrays and scalars
        return _encode(owner, name, value.tolist())
    if isinstance(value, dict):
        return {str(k): _encode(owner, f"{name}.{k}", v) for k, v in value.items()}
    raise ConfigError(
        f"{owner}: field `{name}` cannot be a {type(value).__name__} ({value!r})"
    )


class _Config:
    """Base of the config classes: an immutable, validated JSON object."""

    _kind: ClassVar[str] = ""
    _nested: ClassVar[dict[str, type[_Config]]] = {}
    #: Python name → field name, for fields named like a Python keyword (`lambda_` → `lambda`).
    _renamed: ClassVar[dict[str, str]] = {}
    __slots__ = ("_data",)
    _data: dict[str, Any]

    def __init__(self, **fields: Any) -> None:
        owner = type(self).__name__
        encoded: dict[str, Any] = {}
        for name, value in fields.items():
            if value is DEFAULT:
                continue
            name = self._renamed.get(name, name)
            sub = self._nested.get(name)
            if sub is not None and isinstance(value, dict):
                value = sub.from_dict(value)
            elif sub is not None and value is not None and not isinstance(value, sub):
                raise ConfigError(
                    f"{owner}: field `{name}` must be a {sub.__name__} or a dict, "
                    f"got {type(value).__name__}"
                )
            encoded[name] = _encode(owner, name, value)
        text = _native.config_resolve(self._kind, json.dumps(encoded, allow_nan=False))
        object.__setattr__(self, "_data", json.loads(text))

    def _get(self, name: str) -> Any:
        value = self._data[name]
        sub = self._nested.get(name)
        if sub is not None:
            return sub.from_dict(value)
        if isinstance(value, list):
            return tuple(value)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(
            f"{type(self).__name__} is immutable; use .replace({name}=...) for a changed copy"
        )

    @classmethod
    def from_dict(cls: type[_C], data: dict[str, Any]) -> _C:
        """The config from a (possibly partial) dict of its fields."""
        if not isinstance(data, dict):
            raise ConfigError(f"{cls.__name__}: expected a dict, got {type(data).__name__}")
        obj = cls.__new__(cls)
        _Config.__init__(obj, **{str(k): v for k, v in data.items()})
        return obj

    @classmethod
    def from_json(cls: type[_C], text: str) -> _C:
        """The config from a JSON object (as :meth:`to_json` writes it)."""
        try:
            data = json.loads(text)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{cls.__name__}: not JSON: {e}") from None
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain Python data (a deep copy), nested configs as dicts."""
        copy: dict[str, Any] = json.loads(json.dumps(self._data))
        return copy

    def to_json(self) -> str:
        """The config as a JSON object, every field written out (the Rust struct's serde form)."""
        return json.dumps(self._data)

    def replace(self: _C, **changes: Any) -> _C:
        """A copy with some fields changed (a nested config is replaced as a whole)."""
        data = dict(self._data)
        data.update(changes)
        return type(self).from_dict(data)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, _Config)
        return self._data == other._data

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.to_json()))

    def __repr__(self) -> str:
        python_name = {v: k for k, v in self._renamed.items()}
        parts = ", ".join(f"{python_name.get(k, k)}={self._get(k)!r}" for k in self._data)
        return f"{type(self).__name__}({parts})"

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (type(self).from_json, (self.to_json(),))

    def __copy__(self: _C) -> _C:
        return self

    def __deepcopy__(self: _C, memo: dict[int, Any]) -> _C:
        return self


def _recipe(cls: type[_C], name: str, overrides: dict[str, Any]) -> _C:
    """The named ``GrpConfig`` recipe of grp-core, with some fields changed."""
    data: dict[str, Any] = json.loads(_native.grp_config_recipe(name))
    data.update(overrides)
    return cls.from_dict(data)


class _GrpConfigMethods(_Config):
    """The named recipes of ``GrpConfig`` (defined in grp-core, read from it)."""

    __slots__ = ()

    @classmethod
    def per_step(cls: type[_C], **overrides: Any) -> _C:
        """The recipe before segment references (grp 0.1, ``GrpConfig::per_step`` in Rust):
        per-step references, a softmax over the RP outputs, μ = 3e-4, μ_RP = 1e-3, no layer
        merging, the rest as the defaults; ``overrides`` change fields on top of it."""
        return _recipe(cls, "per_step", overrides)

    @classmethod
    def paper(cls: type[_C], **overrides: Any) -> _C:
        """The paper's recipe (``GrpConfig::paper`` in Rust): independent sigmoid RPs, raw
        inputs, per-step references, μ = 1e-5, μ_RP = 1e-2, exact gradients; ``overrides``
        change fields on top of it (``gradient="paper"`` for the printed formulas)."""
        return _recipe(cls, "paper", overrides)


class _RunConfigMethods(_Config):
    """TOML in and out for ``RunConfig`` (the crate's parser and writer)."""

    __slots__ = ()

    @classmethod
    def from_toml(cls: type[_C], text: str) -> _C:
        """The run config of a TOML document (as ``grp train --config`` reads it)."""
        return cls.from_json(_native.run_config_from_toml(text))

    @classmethod
    def load(cls: type[_C], path: str | os.PathLike[str]) -> _C:
        """Reads a TOML run config file (e.g. the config.toml that ``grp train`` writes)."""
        with open(path, encoding="utf-8") as f:
            return cls.from_json(_native.run_config_from_toml(f.read()))

    def to_toml(self) -> str:
        """The config as TOML, every field written out (as ``grp train`` writes config.toml)."""
        return str(_native.run_config_to_toml(self.to_json()))


def _kinds(cls: type[_Config] = _Config) -> dict[str, type[_Config]]:
    """Every config class below `cls` by its kind (``plant``, ``grp``, …)."""
    out: dict[str, type[_Config]] = {}
    for sub in cls.__subclasses__():
        if sub._kind:
            out[sub._kind] = sub
        out.update(_kinds(sub))
    return out


def _as_json(obj: Any, kind: str) -> str:
    """The JSON of a config argument: a config object of the kind, or a dict of its fields
    (called by the native module as ``grp_model._config._as_json``)."""
    cls = _kinds()[kind]
    if isinstance(obj, cls):
        return obj.to_json()
    if isinstance(obj, dict):
        return cls.from_dict(obj).to_json()
    raise TypeError(f"expected a {cls.__name__} or a dict, got {type(obj).__name__}")

