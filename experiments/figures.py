"""The twin beside the thesis, declared once per experiment (issue 28, item 3).

An experiment declares its comparisons with the thesis beside ``@SUITE.add``
(``comparisons=(Comparison(...), ...)``): the test's name, what the thesis says, and a function
that words the twin's side from the experiment's figures. The same declaration makes the row
of the experiment's report section (from its typed result) and the row of the README's table
(from the committed ``summary.json``): both read the figures :func:`~experiments.registry.flat_figures`
gives, so the words are the same wherever they appear, and reports/readme.py holds only the
tables' layout.

The figures are read through a :class:`FigureReader`, which checks every path against the
experiment's result type (:func:`check_figure_path`): a field renamed in
the code fails the README's render at once, though the committed summary still holds the old
name.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from typing import Any, Callable, Mapping

# (label, figure paths, format): one part of a band cell, the paths' 5th to 95th percentiles over
# the fit's confidence region (`twin bands`), each formatted, "label LOW to HIGH / ..."
BandPart = tuple[str, tuple[str, ...], Callable[[float], str]]


class FigureReader:
    """One experiment's figures by dotted path, each checked against its result type first.

    Parameters
    ----------
    experiment : str
        The experiment's registered name (for the error's words).
    result_type : type
        Its result dataclass; every path read must name a figure of it.
    figures : Mapping[str, Any]
        The figures by path: a summary's block, or ``flat_figures`` of a result.
    """

    def __init__(self, experiment: str, result_type: type, figures: Mapping[str, Any]):
        self.experiment, self.result_type, self._figures = experiment, result_type, figures

    def __call__(self, path: str) -> Any:
        check_figure_path(self.result_type, path)
        try:
            return self._figures[path]
        except KeyError:
            raise MissingFigureError(f"no figure {path!r} of {self.experiment!r} here (a quick run, or a summary "
                                     "from older code: run `twin reproduce`, every chapter, and copy its summary.json "
                                     "to results/)") from None

    def has(self, path: str) -> bool:
        """Whether the figures hold ``path`` (checked against the result type first)."""
        check_figure_path(self.result_type, path)
        return path in self._figures


@dataclass(frozen=True)
class Comparison:
    """One row of the twin beside the thesis.

    Parameters
    ----------
    test : str
        The test's name with the thesis's section ("7.2c trapezoid, ...").
    thesis : str
        What the thesis says or measured (its numbers from model/thesis.py).
    twin : Callable[[FigureReader], str]
        The twin's side, worded from the experiment's figures.
    band : tuple of BandPart
        The figures whose spread over the fit's confidence region the Chapter 7 table shows
        beside the row (empty: no band).
    """

    test: str
    thesis: str
    twin: Callable[[FigureReader], str]
    band: tuple[BandPart, ...] = ()

    def row(self, figures: FigureReader) -> tuple[str, str, str]:
        """The row's three cells: the test, the thesis, the twin."""
        return self.test, self.thesis, self.twin(figures)


@dataclass(frozen=True)
class SideBySide:
    """One experiment's runs side by side (the 2-D simulator beside the twin): the table that
    opens its report section and is the README's table of the same name.

    Parameters
    ----------
    corner : Callable[[FigureReader], str]
        The header's first cell, worded from the figures ("after the same 240 s").
    sides : tuple of (str, str)
        Each column's heading and the path prefix of its figures ("sim2d").
    rows : tuple of (str, Callable)
        Each row's label and a function that words one side from a reader of that side's figures
        (``side("nodes")`` reads ``PREFIX.nodes``).
    """

    corner: Callable[[FigureReader], str]
    sides: tuple[tuple[str, str], ...]
    rows: tuple[tuple[str, Callable[[Callable[[str], Any]], str]], ...]

    def table(self, figures: FigureReader) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
        """The header and the rows, worded from ``figures``."""
        def side(prefix: str) -> Callable[[str], Any]:
            return lambda path: figures(f"{prefix}.{path}")

        header = (self.corner(figures), *(heading for heading, _ in self.sides))
        return header, [(label, *(words(side(prefix)) for _, prefix in self.sides)) for label, words in self.rows]


class MissingFigureError(KeyError):
    """A figure its experiment's type has but these figures lack (a quick run's shorter protocol)."""


class FigurePathError(ValueError):
    """A path that names no figure of an experiment's result type."""


def check_figure_path(result_type: type, path: str) -> None:
    """Raise :class:`FigurePathError` unless ``path`` (a dotted path of :func:`flat_figures`) can name
    a figure of ``result_type``: each step a field of a dataclass, a key of a dict (any key, which
    may itself hold dots), an index of a list. So a reader of figures by path (the README's
    tables) fails at once when a field is renamed, not at the next run."""
    if not _path_fits(result_type, path.split(".")):
        raise FigurePathError(f"{result_type.__name__} has no figure {path!r}")


def _path_fits(kind: Any, parts: list[str]) -> bool:
    """Whether ``parts`` lead from ``kind`` to a figure (a leaf: not an object of fields or keys)."""
    origin = typing.get_origin(kind)
    if not parts:
        return not (dataclasses.is_dataclass(kind) or origin in (dict, Mapping) or kind is dict)
    if kind is Any:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(_path_fits(option, parts) for option in typing.get_args(kind) if option is not type(None))
    if dataclasses.is_dataclass(kind):
        hints = typing.get_type_hints(kind)
        return parts[0] in hints and _path_fits(hints[parts[0]], parts[1:])
    if origin in (dict, Mapping) or kind is dict:
        value = (typing.get_args(kind) or (str, Any))[1]
        return any(_path_fits(value, parts[k:]) for k in range(1, len(parts) + 1))
    if origin in (list, tuple) or kind in (list, tuple):
        args = typing.get_args(kind)
        item = args[0] if args and (origin is not tuple or args[-1] is Ellipsis or len(set(args)) == 1) else Any
        return parts[0].isdigit() and _path_fits(item, parts[1:])
    return False


def pct(x: float | None) -> str:
    """A fraction as a whole percentage ("-" for none)."""
    return "-" if x is None else f"{100 * x:.0f}%"


def cm(x: float | None, digits: int = 1) -> str:
    """Metres in centimetres ("-" for none)."""
    return "-" if x is None else f"{100 * x:.{digits}f} cm"


def markdown_table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    """A Markdown table's lines: the header, the rule, one line a row (the one layout of the
    report's tables and the README's)."""
    return ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |",
            *("| " + " | ".join(row) + " |" for row in rows)]
