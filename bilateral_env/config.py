"""Typed, validated configuration.

YAML files under ``bilateral_env/configs/`` (package data) hold data only. They are loaded into frozen dataclasses by
:func:`from_mapping`, which refuses unknown keys (a misspelt key is an error that names it), missing
keys, and values outside the bounds declared in each field's metadata. Nothing is clamped or guessed.

A field declares bounds with ``field(metadata=bounds(lo, hi))``; ``lo``/``hi`` are inclusive unless
``open_lo``/``open_hi`` is set (for strictly positive values).
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

# The YAML files are package data (a wheel ships them), found through importlib.resources; wheels install
# unzipped, so the folder is a real directory that the digest of configs and users can list.
CONFIG_DIR = Path(str(importlib.resources.files("bilateral_env") / "configs"))

T = TypeVar("T")


class UserError(Exception):
    """An expected error in what the user gave (a file, a flag, a value); its message names what is wrong.

    ``bilateral-bench`` prints it as one line, with no traceback (benchmarks/cli.py).
    """


class ConfigError(UserError, ValueError):
    """A configuration value is missing, unknown, of the wrong type, or out of range."""


def bounds(lo: float | None = None, hi: float | None = None, *, open_lo: bool = False,
           open_hi: bool = False) -> dict[str, Any]:
    """Field metadata declaring the admissible range of a number (or of every element of a tuple)."""
    return {"lo": lo, "hi": hi, "open_lo": open_lo, "open_hi": open_hi}


def interval(lo: float | None = None, hi: float | None = None) -> dict[str, Any]:
    """Field metadata of a (low, high) pair drawn from uniformly: both within [lo, hi], and low <= high
    (a reversed pair would be a silently reversed draw)."""
    return bounds(lo, hi) | {"interval": True}


def config_path(name: str) -> Path:
    """Path of a shipped config file, with a clear error when it is missing."""
    path = CONFIG_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    return path


def load_yaml(path: str | Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    with path.open() as f:
        try:
            return yaml.safe_load(f)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{path}: not valid YAML: {_yaml_problem(exc)}") from exc


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """PyYAML's message on one line, with the 1-based line and column where it has one."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark else " ".join(problem.split())


def _check_bounds(value: float, meta: dict[str, Any], where: str) -> None:
    if not math.isfinite(value):
        raise ConfigError(f"{where}: must be finite, got {value!r}")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("open_lo") and value == lo)):
        op = ">" if meta.get("open_lo") else ">="
        raise ConfigError(f"{where}: {value!r} out of range, must be {op} {lo}")
    if hi is not None and (value > hi or (meta.get("open_hi") and value == hi)):
        op = "<" if meta.get("open_hi") else "<="
        raise ConfigError(f"{where}: {value!r} out of range, must be {op} {hi}")


def _coerce(tp: Any, value: Any, meta: dict[str, Any], where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, where)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(inner[0], value, meta, where)
    if origin is typing.Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(f"{where}: {value!r} is not one of {list(choices)}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {type(value).__name__}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, meta, f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        pair = tuple(_coerce(a, v, meta, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
        if meta.get("interval") and pair[0] > pair[1]:
            raise ConfigError(f"{where}: {list(pair)} is reversed, the range is [low, high] with low <= high")
        return pair
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        _, vt = typing.get_args(tp)
        return {str(k): _coerce(vt, v, meta, f"{where}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        _check_bounds(value, meta, where)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        _check_bounds(value, meta, where)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    raise TypeError(f"{where}: unsupported config field type {tp!r}")


def from_mapping(cls: type[T], data: Any, where: str | None = None) -> T:
    """Build dataclass ``cls`` from a mapping; unknown, missing or out-of-range keys raise ConfigError."""
    where = where or cls.__name__
    if isinstance(data, cls):
        return data
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; valid keys are {sorted(fields)}")
    kwargs = {}
    for name, f in fields.items():
        if name not in data:
            has_default = (f.default is not dataclasses.MISSING
                           or f.default_factory is not dataclasses.MISSING)
            if has_default:
                continue
            raise ConfigError(f"{where}: missing key {name!r}")
        kwargs[name] = _coerce(hints[name], data[name], dict(f.metadata), f"{where}.{name}")
    return cls(**kwargs)


def replace_checked(obj: T, overrides: dict[str, Any], where: str | None = None) -> T:
    """Return ``obj`` with ``overrides`` applied, validated exactly as a config file would be."""
    merged = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}
    where = where or type(obj).__name__
    unknown = sorted(set(overrides) - set(merged))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; valid keys are {sorted(merged)}")
    merged.update({key: _partial_override(merged[key], value, f"{where}.{key}") for key, value in overrides.items()})
    as_plain = {k: dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v for k, v in merged.items()}
    return from_mapping(type(obj), as_plain, where)


def _partial_override(current: Any, value: Any, where: str) -> Any:
    """A mapping over a nested config keeps the keys it does not name: over a dataclass, or over a table of
    them (per-stage entries, e.g. ``patient.spastic.stages.5``); anything else replaces the value."""
    if not isinstance(value, dict):
        return value
    if dataclasses.is_dataclass(current):
        return replace_checked(current, value, where)
    if isinstance(current, dict) and current and all(dataclasses.is_dataclass(v) for v in current.values()):
        named = {str(k): _partial_override(current.get(str(k)), v, f"{where}.{k}") for k, v in value.items()}
        return {**current, **named}
    return value


def to_plain(obj: Any) -> Any:
    """A dataclass config as plain YAML/JSON-able data (tuples become lists)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    return obj
