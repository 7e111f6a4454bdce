"""The comparisons with the thesis declared beside ``@SUITE.add`` (experiments/figures.py): one
declaration words the report section's row and the README's, from the same figures."""

from dataclasses import dataclass

import pytest

from experiments.figures import Comparison, FigurePathError, MissingFigureError
from experiments.registry import Suite, flat_figures


@dataclass
class Leg:
    error_m: float


@dataclass
class ToyResult:
    legs: dict[str, Leg]
    label: str


def _toy_suite() -> Suite:
    suite = Suite("experiments.suite")
    suite._loaded = True  # the toy alone: the real suite's modules are not imported into it
    comparisons = (Comparison("toy test", "the thesis says 1 cm",
                              lambda g: f"{100 * g('legs.a.error_m'):.1f} cm and {100 * g('legs.b.error_m'):.1f} cm"),)
    suite.add("toy", chapter=8, place="8.9", title="A toy", summary="a toy", report=lambda r: [f"label {r.label}"],
              comparisons=comparisons)(_run)
    return suite


def _run(context) -> ToyResult:
    return ToyResult({}, "")


def test_the_report_and_the_readme_row_are_one_declaration():
    experiment = _toy_suite()["toy"]
    result = ToyResult({"a": Leg(0.012), "b": Leg(0.034)}, "x")
    section = experiment.section(result)
    assert section[:3] == ["| beside the thesis | thesis | twin |", "| --- | --- | --- |",
                           "| toy test | the thesis says 1 cm | 1.2 cm and 3.4 cm |"]
    assert section[-1] == "label x"
    summary_block = flat_figures(result)  # what summary.json holds for it, and the README reads
    assert experiment.comparisons[0].row(experiment.reader(summary_block)) == ("toy test", "the thesis says 1 cm",
                                                                               "1.2 cm and 3.4 cm")


def test_a_run_without_the_protocol_s_figures_says_so_and_a_wrong_path_fails():
    """A quick run that lacks a figure gets a sentence, not a traceback or a half row; a path the
    result type cannot have is an error at once."""
    experiment = _toy_suite()["toy"]
    section = experiment.section(ToyResult({"a": Leg(0.01)}, "y"))
    assert section[0].startswith("Beside the thesis: the comparison needs the thesis's protocol")
    assert section[-1] == "label y"
    reader = experiment.reader({"legs.a.error_m": 0.01})
    with pytest.raises(MissingFigureError):
        reader("legs.b.error_m")
    with pytest.raises(FigurePathError, match="ToyResult has no figure 'legs.a.error_cm'"):
        reader("legs.a.error_cm")
    with pytest.raises(FigurePathError):
        reader("legs.a")  # an object, not a figure
    assert reader.has("legs.a.error_m") and not reader.has("legs.c.error_m")
