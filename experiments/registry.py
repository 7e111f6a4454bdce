"""The experiments `twin run` knows, each registered by its own module (experiments/suite/).

An experiment module declares, beside its ``run``, everything the rest of the project needs
about it, with :meth:`Suite.add` (as dm_control's ``@SUITE.add`` registers a task)::

    @SUITE.add("step-response", chapter=7, place="7.2a", title="§7.2a Step response of the drive (Fig 7.2)",
               summary="a 0.1 m position step, cases 1, 2, 3", full={"record_s": 3.0},
               quick={"record_s": 1.5}, report=section)
    def run(context, record_s: float) -> StepResponseResult: ...

``run``'s return annotation is the experiment's typed result (a dataclass, units in the field
names): ``metrics.json`` is that dataclass as JSON and is read back into it
(:func:`result_from_json`), so a renamed field fails when the metrics are read, with the
field's name, not as a missing key somewhere in a report. ``report(result)`` gives the lines of
the experiment's section in its chapter's report; ``comparisons`` (experiments/figures.py) are its
rows beside the thesis, which open that section and make the README's chapter tables. One module may register several variants of
one protocol (decorators stacked, each with its own ``variant`` options).
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from experiments.figures import Comparison, FigureReader, MissingFigureError, SideBySide, markdown_table
from model.arenas import UnknownNameError

CHAPTERS = {4: "Chapter 4: the growing cell structure (2-D simulator)",
            5: "Chapter 5: the thesis's simulations (2-D simulator; the twin too where the room fits)",
            7: "Chapter 7: the hardware tests on the twin",
            8: "Chapter 8: mapping and navigation on the twin",
            None: "Demonstrations"}


class ResultError(ValueError):
    """A metrics file does not hold the experiment's result (a field missing, unknown or mistyped)."""


@dataclass(frozen=True)
class Experiment:
    """One registered experiment: what it reproduces, how to run it, what it returns, its report."""

    name: str
    chapter: int | None  # the thesis's chapter it reproduces (None: a demonstration)
    title: str  # its report section's heading, with the section and figure numbers
    summary: str  # one line for `twin list`
    run_function: Callable[..., Any]
    result_type: type
    report: Callable[[Any], list[str]]
    variant: Mapping[str, Any] = field(default_factory=dict)  # options fixed for this variant
    full: Mapping[str, Any] = field(default_factory=dict)  # the thesis's protocol
    quick: Mapping[str, Any] = field(default_factory=dict)  # a short run for tests and previews
    place: str = ""  # where its section stands in its chapter: the thesis's section number, as a sort key
    comparisons: tuple[Comparison, ...] = ()  # its rows beside the thesis (experiments/figures.py)
    side_by_side: SideBySide | None = None  # its runs side by side (experiments/figures.py)

    def options(self, quick: bool) -> dict[str, Any]:
        """The keyword arguments ``run`` is called with."""
        return {**self.variant, **(self.quick if quick else self.full)}

    def run(self, context) -> Any:
        """Run it in ``context`` (experiments/context.py) with the options its quickness asks for."""
        result = self.run_function(context, **{**self.options(context.quick), **context.overrides.options})
        if not isinstance(result, self.result_type):
            raise TypeError(f"{self.name}: run returned {type(result).__name__}, not {self.result_type.__name__}")
        return result

    def section(self, result: Any) -> list[str]:
        """Its report section: its runs side by side and its rows beside the thesis (the README's
        words), then its own lines."""
        reader = self.reader(flat_figures(result))
        lines = []
        if self.side_by_side is not None:
            header, rows = self.side_by_side.table(reader)
            lines += [*markdown_table(header, rows), ""]
        if self.comparisons:
            try:
                rows = [c.row(reader) for c in self.comparisons]
            except MissingFigureError:
                lines += ["Beside the thesis: the comparison needs the thesis's protocol (this run is shorter).", ""]
            else:
                lines += [*markdown_table(("beside the thesis", "thesis", "twin"), rows), ""]
        return lines + self.report(result)

    def reader(self, figures: Mapping[str, Any]) -> FigureReader:
        """A reader of its ``figures`` (a summary's block or flat_figures of its result) by path."""
        return FigureReader(self.name, self.result_type, figures)


class Suite:
    """The registry (one instance, :data:`SUITE`); experiments add themselves at import."""

    def __init__(self, package: str):
        self._package = package
        self._experiments: dict[str, Experiment] = {}
        self._loaded = False

    def add(self, name: str, *, chapter: int | None, place: str, title: str, summary: str,
            report: Callable[[Any], list[str]],
            variant: Mapping[str, Any] | None = None, full: Mapping[str, Any] | None = None,
            quick: Mapping[str, Any] | None = None, comparisons: tuple[Comparison, ...] = (),
            side_by_side: SideBySide | None = None):
        """Register the decorated ``run(context, **options) -> Result`` under ``name``; ``place``
        orders the sections of a chapter (the thesis's section number, "8.3.2" after "8.3.1");
        ``comparisons`` are its rows beside the thesis, ``side_by_side`` its runs side by side, each
        in its report and the README."""
        if chapter not in CHAPTERS:
            raise ValueError(f"{name}: chapter {chapter!r} is not one of {sorted(CHAPTERS, key=str)}")

        def register(run_function: Callable[..., Any]) -> Callable[..., Any]:
            if name in self._experiments:
                raise ValueError(f"experiment {name!r} is registered twice")
            result_type = typing.get_type_hints(run_function).get("return")
            if not (isinstance(result_type, type) and dataclasses.is_dataclass(result_type)):
                raise TypeError(f"{name}: run must be annotated to return a dataclass, got {result_type!r}")
            if "run" in {f.name for f in dataclasses.fields(result_type)}:
                raise TypeError(f"{name}: a result may not have a field named 'run' (metrics.json's provenance)")
            self._experiments[name] = Experiment(name, chapter, title, summary, run_function, result_type, report,
                                                 dict(variant or {}), dict(full or {}), dict(quick or {}), place,
                                                 tuple(comparisons), side_by_side)
            return run_function

        return register

    def _load(self) -> None:
        """Import every module of the suite package once (each registers itself)."""
        if not self._loaded:
            package = importlib.import_module(self._package)
            for module in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
                importlib.import_module(f"{self._package}.{module.name}")
            self._loaded = True

    def __getitem__(self, name: str) -> Experiment:
        self._load()
        try:
            return self._experiments[name]
        except KeyError:
            raise UnknownNameError(f"unknown experiment {name!r}; known experiments: "
                                   f"{', '.join(self.names())}") from None

    def names(self, chapter: int | None | str = "any") -> list[str]:
        """The experiments' names (of one chapter if asked), by chapter, then by place."""
        self._load()
        chosen = [e for e in self._experiments.values() if chapter == "any" or e.chapter == chapter]
        return [e.name for e in sorted(chosen, key=lambda e: (e.chapter is None, e.chapter or 0, e.place, e.name))]

    def __iter__(self):
        return (self[name] for name in self.names())

    def __len__(self) -> int:
        return len(self.names())


SUITE = Suite("experiments.suite")


def get_experiment(name: str) -> Experiment:
    return SUITE[name]


# ------------------------------------------------------------------ results as JSON

def result_to_json(result: Any) -> dict:
    """A result dataclass as plain JSON types (nested dataclasses become objects)."""
    return _plain(dataclasses.asdict(result))


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalars
        return value.item()
    return value


def result_from_json(result_type: type, data: Any, where: str = "metrics") -> Any:
    """Rebuild ``result_type`` from its JSON, checking every field against its annotation."""
    return _build(result_type, data, where)


def _build(kind: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(kind)
    if kind is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(kind)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return _build(option, value, where)
            except ResultError as error:
                errors.append(str(error))
        raise ResultError(errors[0] if errors else f"{where}: got {value!r}")
    if dataclasses.is_dataclass(kind):
        if not isinstance(value, dict):
            raise ResultError(f"{where}: expected an object for {kind.__name__}, got {type(value).__name__}")
        hints = typing.get_type_hints(kind)
        names = {f.name for f in dataclasses.fields(kind)}
        unknown, missing = set(value) - names, names - set(value)
        if unknown or missing:
            raise ResultError(f"{where}: {kind.__name__} " + "; ".join(
                part for part in (f"has no field(s) {sorted(unknown)}" if unknown else "",
                                  f"lacks {sorted(missing)}" if missing else "") if part))
        return kind(**{name: _build(hints[name], value[name], f"{where}.{name}") for name in names})
    if origin in (dict, Mapping) or kind is dict:
        if not isinstance(value, dict):
            raise ResultError(f"{where}: expected an object, got {type(value).__name__}")
        args = typing.get_args(kind) or (str, Any)
        return {k: _build(args[1], v, f"{where}.{k}") for k, v in value.items()}
    if origin in (list, tuple) or kind in (list, tuple):
        if not isinstance(value, list):
            raise ResultError(f"{where}: expected a list, got {type(value).__name__}")
        args = typing.get_args(kind)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise ResultError(f"{where}: expected {len(args)} items, got {len(value)}")
            return tuple(_build(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
        item = args[0] if args else Any
        built = [_build(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(built) if origin is tuple else built
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ResultError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ResultError(f"{where}: expected a whole number, got {value!r}")
        return value
    if kind in (bool, str):
        if not isinstance(value, kind):
            raise ResultError(f"{where}: expected {kind.__name__}, got {value!r}")
        return value
    raise ResultError(f"{where}: cannot read a value of type {kind!r}")


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, (int, float, str, bool))


def flat_figures(result: Any) -> dict[str, Any]:
    """A result's scalars, and its lists of scalars or of scalar pairs, by dotted path (series of
    records are left to its metrics.json)."""
    flat: dict[str, Any] = {}

    def walk(value: Any, path: str) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(item, f"{path}.{key}" if path else str(key))
        elif isinstance(value, list):
            if all(_scalar(v) or (isinstance(v, list) and all(_scalar(x) for x in v)) for v in value):
                flat[path] = value
        else:
            flat[path] = value

    walk(result_to_json(result) if dataclasses.is_dataclass(result) else result, "")
    return flat
