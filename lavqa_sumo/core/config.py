"""Typed, frozen configuration built from TOML overrides, strictly.

Defaults live in the dataclasses; a TOML file only overrides them. An unknown key, a value of the wrong
type or a value out of range is an :class:`InputError` whose one-line message names the file, the key
and the problem, e.g. ``experiments/merge.toml: ego.depart_speed_mps: low 12.0 > high 9.0``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

__all__ = ["InputError", "Range", "load_toml", "from_mapping", "check"]


class InputError(Exception):
    """A problem with user input, reported as one line (file, key, problem) and exit code 2."""


class FieldError(ValueError):
    """Raised inside ``__post_init__`` to name the offending field; wrapped into :class:`InputError`."""

    def __init__(self, key: str, problem: str):
        super().__init__(problem)
        self.key = key
        self.problem = problem


def check(condition: bool, key: str, problem: str) -> None:
    """Raise :class:`FieldError` for ``key`` unless ``condition`` holds (validation without ``assert``)."""
    if not condition:
        raise FieldError(key, problem)


@dataclasses.dataclass(frozen=True)
class Range:
    """A closed interval ``[low, high]`` from which a trial draws a value uniformly.

    In TOML: ``[low, high]``, or a single number for a fixed value.
    """

    low: float
    high: float

    def __post_init__(self):
        check(math.isfinite(self.low) and math.isfinite(self.high), "", "must be finite numbers")
        check(self.low <= self.high, "", f"low {self.low} > high {self.high}")

    def draw(self, rng) -> float:
        """One uniform draw from ``rng`` (a ``numpy.random.Generator``); always consumes one number."""
        u = rng.random()
        return float(self.low + (self.high - self.low) * u)

    @property
    def mid(self) -> float:
        return 0.5 * (self.low + self.high)


def load_toml(path: Path) -> dict[str, Any]:
    """Read a TOML file; a missing file, a byte that is not UTF-8 or a syntax error is an
    :class:`InputError` naming it."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: invalid TOML: {exc}") from None
    except UnicodeDecodeError as exc:  # TOML is UTF-8
        raise InputError(f"{path}: not UTF-8 text: byte {exc.object[exc.start]:#04x} at offset {exc.start}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def _convert(tp: Any, value: Any, key: str, source: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(args[0], value, key, source)
    if dataclasses.is_dataclass(tp) and tp is not Range:
        if not isinstance(value, dict):
            raise InputError(f"{source}: {key}: expected a table, got {_describe(value)}")
        return from_mapping(tp, value, source=source, prefix=key)
    if tp is Range:
        if isinstance(value, bool):
            raise InputError(f"{source}: {key}: expected [low, high] or a number, got {_describe(value)}")
        if isinstance(value, (int, float)):
            value = [value, value]
        if not (
            isinstance(value, list)
            and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            raise InputError(f"{source}: {key}: expected [low, high] or a number, got {_describe(value)}")
        try:
            return Range(float(value[0]), float(value[1]))
        except FieldError as exc:
            raise InputError(f"{source}: {key}: {exc.problem}") from None
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list):
            raise InputError(f"{source}: {key}: expected a list, got {_describe(value)}")
        item_tp = args[0]
        return tuple(_convert(item_tp, v, f"{key}[{i}]", source) for i, v in enumerate(value))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{source}: {key}: expected a number, got {_describe(value)}")
        if not math.isfinite(value):
            raise InputError(f"{source}: {key}: must be finite, got {value}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"{source}: {key}: expected an integer, got {_describe(value)}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise InputError(f"{source}: {key}: expected true or false, got {_describe(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise InputError(f"{source}: {key}: expected a string, got {_describe(value)}")
        return value
    raise TypeError(f"unsupported config type {tp!r} for {key}")  # a programming error, not user input


def from_mapping(cls, data: dict[str, Any], *, source: str, prefix: str = ""):
    """Build the frozen dataclass ``cls`` from ``data`` (a parsed TOML table), strictly.

    ``source`` names the file in messages, ``prefix`` the table (``"ego"`` -> ``ego.depart_pos_m``).
    Fields not in ``data`` keep their defaults; a field without a default is required.
    """
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    dot = f"{prefix}." if prefix else ""
    unknown = sorted(set(data) - set(fields))
    if unknown:
        known = ", ".join(sorted(fields))
        raise InputError(f"{source}: {dot}{unknown[0]}: unknown key (known keys: {known})")
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], f"{dot}{name}", source)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise InputError(f"{source}: {dot}{name}: required key is missing")
    try:
        return cls(**kwargs)
    except FieldError as exc:
        key = f"{dot}{exc.key}" if exc.key else prefix
        raise InputError(f"{source}: {key}: {exc.problem}") from None
