"""A run spec: an experiment, a seed and overrides of any parameter by its dotted path.

Three trees can be overridden, each path checked against its tree before anything runs:

* the parameter set, ``GROUP.FIELD`` (model/params.py): ``drive.gearbox_friction_nm=0.08``;
* the twin's configuration, ``FIELD`` or ``eeruf|sonar|magnetometer.FIELD`` (twin/runtime.py
  TwinConfig): ``floor=carpet``, ``eeruf.period_s=0.15``; it applies to every twin the
  experiment makes through its context (the experiment's own choices are replaced);
* the experiment's options, ``options.NAME`` (its ``full``/``quick`` declaration):
  ``options.seconds=600``.

An unknown path, a value of the wrong type and a value out of its range are each a
:class:`SpecError` (a ValueError, so the command line makes it a one-line error, exit 2) naming
the path.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any

from model.arenas import ARENAS, FLOOR_TYPES
from model.params import DEFAULT_PARAMS, ParameterError, RobotParams, as_dict
from controllers.host_api import COMPENSATOR_CASES
from twin.runtime import TwinConfig

CONFIG_CHOICES = {"floor": tuple(FLOOR_TYPES), "arena": tuple(ARENAS),
                  "drive_case": tuple(c for c in COMPENSATOR_CASES if c != "steering")}
NOT_OVERRIDABLE = {"seed": "the seed is the run's own (--seed, --seeds)", "start_pose": "the experiment places the robot"}


class SpecError(ValueError):
    """A run spec that cannot run (the message names the path and why)."""


@dataclass(frozen=True)
class RunSpec:
    """What one run is: the experiment, its seed, its quickness and its overrides (path -> value)."""

    experiment: str
    seed: int = 0
    quick: bool = False
    overrides: tuple[tuple[str, Any], ...] = ()

    def as_json(self) -> dict:
        return {"experiment": self.experiment, "seed": self.seed, "quick": self.quick,
                "overrides": {path: value for path, value in self.overrides}}

    @property
    def key(self) -> str:
        """A folder name: the experiment, the seed and a hash of the rest."""
        digest = hashlib.sha256(json.dumps(self.as_json(), sort_keys=True).encode()).hexdigest()[:10]
        return f"{self.experiment}-seed{self.seed}-{digest}"


@dataclass(frozen=True)
class Overrides:
    """Checked overrides, split by the tree they change."""

    params: RobotParams = DEFAULT_PARAMS
    config: dict[str, Any] = field(default_factory=dict)  # dotted path in TwinConfig -> value
    options: dict[str, Any] = field(default_factory=dict)
    given: tuple[tuple[str, Any], ...] = ()

    def configure(self, config: TwinConfig) -> TwinConfig:
        """``config`` with the configuration overrides applied."""
        return apply_config(config, self.config)


def parse_assignment(text: str) -> tuple[str, str]:
    """``PATH=VALUE`` into its parts (the value still text)."""
    path, sep, value = text.partition("=")
    if not sep or not path.strip() or value.strip() == "":
        raise SpecError(f"an override is PATH=VALUE (as drive.gearbox_friction_nm=0.08), got {text!r}")
    return path.strip(), value.strip()


def _coerce(path: str, kind: Any, value: Any) -> Any:
    """``value`` (text, or already typed) as ``kind``; SpecError naming ``path`` otherwise."""
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        options = [k for k in typing.get_args(kind) if k is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() == "none"):
            if type(None) in typing.get_args(kind):
                return None
        errors = []
        for option in options:
            try:
                return _coerce(path, option, value)
            except SpecError as error:
                errors.append(error)
        raise errors[0]
    if kind is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no"):
            return value.lower() in ("true", "1", "yes")
        raise SpecError(f"{path} takes true or false, got {value!r}")
    if kind is int:
        try:
            number = float(value) if isinstance(value, str) else value
        except ValueError:
            number = None
        if isinstance(number, bool) or not isinstance(number, (int, float)) or not math.isfinite(number) \
                or number != int(number):
            raise SpecError(f"{path} takes a whole number, got {value!r}")
        return int(number)
    if kind is float:
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise SpecError(f"{path} takes a number, got {value!r}") from None
        if isinstance(value, bool) or not math.isfinite(number):
            raise SpecError(f"{path} takes a finite number, got {value!r}")
        return number
    if kind is str:
        if not isinstance(value, str):
            raise SpecError(f"{path} takes a name, got {value!r}")
        return value
    if origin is tuple or kind is tuple:
        items = value.strip().strip("()").split(",") if isinstance(value, str) else list(value)
        args = typing.get_args(kind)
        if args and args[-1] is not Ellipsis:
            if len(items) != len(args):
                raise SpecError(f"{path} takes {len(args)} comma-separated values, got {value!r}")
            return tuple(_coerce(path, a, v) for a, v in zip(args, items))
        return tuple(_coerce(path, args[0] if args else str, v) for v in items)
    raise SpecError(f"{path} cannot be overridden from the command line (type {kind!r})")


def _field_type(cls: type, name: str, path: str) -> Any:
    hints = typing.get_type_hints(cls)
    if name not in hints or name not in {f.name for f in dataclasses.fields(cls)}:
        known = ", ".join(f.name for f in dataclasses.fields(cls))
        raise SpecError(f"unknown parameter path {path!r}: {cls.__name__} has no {name!r} (it has {known})")
    return hints[name]


def _check_param(params: RobotParams, path: str, value: Any) -> RobotParams:
    group, _, name = path.partition(".")
    current = getattr(params, group)
    typed = _coerce(path, _field_type(type(current), name, path), value)
    try:
        return params.with_changes(**{group: {name: typed}})
    except ParameterError as error:
        raise SpecError(f"{path}={value}: {error}") from None


def _check_config(path: str, value: Any) -> Any:
    head, _, rest = path.partition(".")
    if head in NOT_OVERRIDABLE:
        raise SpecError(f"{path} cannot be overridden: {NOT_OVERRIDABLE[head]}")
    kind = _field_type(TwinConfig, head, path)
    if rest:
        if not (isinstance(kind, type) and dataclasses.is_dataclass(kind)):
            raise SpecError(f"unknown parameter path {path!r}: {head} has no fields")
        typed = _coerce(path, _field_type(kind, rest, path), value)
        try:
            dataclasses.replace(kind(), **{rest: typed})
        except (TypeError, ValueError) as error:
            raise SpecError(f"{path}={value}: {error}") from None
        return typed
    if dataclasses.is_dataclass(kind):
        raise SpecError(f"{path} is a group: override one of its fields ({head}.FIELD)")
    typed = _coerce(path, kind, value)
    if head in CONFIG_CHOICES and typed not in CONFIG_CHOICES[head]:
        raise SpecError(f"{path} must be one of {', '.join(CONFIG_CHOICES[head])}, got {typed!r}")
    try:
        TwinConfig(**{head: typed})  # the configuration's own checks (tyre_friction > 0)
    except (TypeError, ValueError) as error:
        raise SpecError(f"{path}={value}: {error}") from None
    return typed


def apply_config(config: TwinConfig, overrides: dict[str, Any]) -> TwinConfig:
    for path, value in overrides.items():
        head, _, rest = path.partition(".")
        if rest:
            config = dataclasses.replace(config, **{head: dataclasses.replace(getattr(config, head), **{rest: value})})
        else:
            config = dataclasses.replace(config, **{head: value})
    return config


PARAM_GROUPS = tuple(f.name for f in dataclasses.fields(RobotParams))


def check_overrides(experiment, assignments, params: RobotParams = DEFAULT_PARAMS) -> Overrides:
    """Check ``assignments`` (``PATH=VALUE`` texts, or (path, value) pairs) for ``experiment``
    (a registered Experiment); the typed overrides, split by tree."""
    pairs = [parse_assignment(a) if isinstance(a, str) else tuple(a) for a in assignments]
    seen: set[str] = set()
    config, options, given = {}, {}, []
    for path, value in pairs:
        if path in seen:
            raise SpecError(f"{path} is overridden twice")
        seen.add(path)
        head = path.split(".")[0]
        if head in PARAM_GROUPS:
            if path.count(".") != 1:
                raise SpecError(f"unknown parameter path {path!r}: a parameter is GROUP.FIELD, as drive.gearbox_friction_nm")
            params = _check_param(params, path, value)
            typed = getattr(getattr(params, head), path.split(".")[1])
        elif head == "options":
            name = path.partition(".")[2]
            declared = experiment.options(False)
            if name not in declared:
                raise SpecError(f"unknown option {path!r} of {experiment.name}: its options are "
                                f"{', '.join('options.' + n for n in declared) or 'none'}")
            typed = _coerce(path, typing.get_type_hints(experiment.run_function)[name], value)
            options[name] = typed
        elif head in {f.name for f in dataclasses.fields(TwinConfig)}:
            typed = _check_config(path, value)
            config[path] = typed
        else:
            raise SpecError(f"unknown parameter path {path!r}: it starts with a parameter group "
                            f"({', '.join(PARAM_GROUPS)}), a field of the twin's configuration "
                            f"({', '.join(f.name for f in dataclasses.fields(TwinConfig))}) or options.")
        given.append((path, typed))
    return Overrides(params, config, options, tuple(given))


def params_hash(params: RobotParams, config: dict[str, Any] | None = None) -> str:
    """A hash of the full parameter set and the configuration overrides."""
    payload = json.dumps({"params": as_dict(params), "config": config or {}}, sort_keys=True, default=repr)
    return hashlib.sha256(payload.encode()).hexdigest()
