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
the path. Out of range is the tree's own check (a negative friction, a sonar period shorter
than its range timer) and, for every number, OVERRIDE_SPAN: an override stays within a factor
of 1000 of the value it replaces, so that a typo (1e300 N m of friction, an option of 1e9 s)
is refused before the run rather than running without end; an experiment's option that is
positive stays positive.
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
# CHOSEN: a number may move a factor of 1000 either way from the value it replaces (a value
# replacing 0, or one of a tuple that holds a 0, anything up to that): wide enough for every study the project makes (sweeps span a
# factor of a few), narrow enough that the run stays the same robot and ends (issue 30).
OVERRIDE_SPAN = 1000.0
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


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_number(path: str, value: float, scale: float, non_negative: bool, zero_ok: bool,
                  from_zero: bool = False) -> None:
    if non_negative and value < 0:
        raise SpecError(f"{path} must be {'at least' if zero_ok else 'more than'} 0, got {value!r}")
    if value == 0:
        if not zero_ok:
            raise SpecError(f"{path} must be more than 0 (the experiment's own is {scale:g}), got {value!r}")
        return
    low, high = (scale / OVERRIDE_SPAN, scale * OVERRIDE_SPAN) if scale else (0.0, OVERRIDE_SPAN)
    if from_zero:  # the value it replaces holds a 0: anything from 0 up is as near (a sample near 0)
        low = 0.0
    if not low <= abs(value) <= high:
        raise SpecError(f"{path}={value!r} is out of range: an override stays within a factor of {OVERRIDE_SPAN:g} of "
                        f"the value it replaces ({scale:g}), so {low:g} to {high:g} in size")


def check_span(path: str, value: Any, reference: Any, zero_ok: bool = True) -> None:
    """``value`` (a number, or a tuple of them) against the value it replaces: the same sign
    where that is not negative, zero only if ``zero_ok`` (or the reference is zero), and in
    size within OVERRIDE_SPAN of it (a tuple against its largest element). Names and flags
    pass; so does a value replacing None (nothing to compare with). A tuple whose reference holds a 0
    (the steering belts' misalignment, aligned on wheel 1) has no lower bound: a hypercube's
    sample of it near 0 is a run like any other."""
    values = value if isinstance(value, tuple) else (value,)
    references = reference if isinstance(reference, tuple) else (reference,)
    references = tuple(r for r in references if _is_number(r))
    if not references or not all(_is_number(v) for v in values):
        return
    scale = max(abs(r) for r in references)
    from_zero = any(r == 0 for r in references)
    for number in values:
        _check_number(path, number, scale, all(r >= 0 for r in references), zero_ok or from_zero, from_zero)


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
        changed = params.with_changes(**{group: {name: typed}})  # the parameter set's own checks first
    except ParameterError as error:
        raise SpecError(f"{path}={value}: {error}") from None
    check_span(path, typed, getattr(current, name))
    return changed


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
        check_span(path, typed, getattr(kind(), rest))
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
    check_span(path, typed, getattr(TwinConfig(), head))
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
            check_span(path, typed, declared[name], zero_ok=False)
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
