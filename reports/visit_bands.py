"""The navigation runs' per-visit errors as bands over seeds (issue 25, item 5).

A Chapter 8 navigation run's visits table (``visits*.csv``, experiments/visits.py) gives, per
visit, the error the robot sensed, |S_e| (``estimated_error_m``), and its true error
(``true_error_m``, scored against the ground truth the robot never sees). One seed's line says
little where the maps are chaotic in their details; over the seeds of `twin reproduce --full`
each visit's median and interquartile range say what the twin predicts. A visit's band is taken
over the runs that reached it (a run a collision ended has fewer visits), and the count is kept.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# the visits tables a run writes, and the run they are: the §8.3/§8.4 pair, and resync's one run
VISIT_TABLES = {"visits_without_correction.csv": "without correction", "visits_with_correction.csv": "with correction",
                "visits.csv": "with correction"}
ERRORS = {"estimated_error_m": "|S_e| (sensed)", "true_error_m": "true error"}


def read_visits(path: Path) -> dict[str, list[float]]:
    """A visits table's two error columns, in visit order."""
    with path.open(newline="") as file:
        rows = list(csv.DictReader(file))
    return {column: [float(r[column]) for r in rows] for column in ERRORS}


def visit_bands(runs_dir: Path) -> dict[str, dict]:
    """Per navigation run kind (``VISIT_TABLES``'s names) found under ``runs_dir`` (a sweep's
    ``runs/``: one folder a seed), and per error column: each visit's median, quartiles and how
    many runs reached it, as lists in visit order. Empty where the experiment has no visits."""
    found: dict[str, list[dict[str, list[float]]]] = {}
    for file, kind in VISIT_TABLES.items():
        for table in sorted(Path(runs_dir).glob(f"*/{file}")):
            found.setdefault(kind, []).append(read_visits(table))
    bands = {}
    for kind, runs in found.items():
        longest = max(len(r["true_error_m"]) for r in runs)
        bands[kind] = {"runs": len(runs), "reached": [sum(len(r["true_error_m"]) > k for r in runs) for k in range(longest)]}
        for column in ERRORS:
            per_visit = [[r[column][k] for r in runs if len(r[column]) > k] for k in range(longest)]
            q25, median, q75 = (np.array([np.percentile(v, q) for v in per_visit]) for q in (25, 50, 75))
            bands[kind][column] = {"median": _rounded(median), "q25": _rounded(q25), "q75": _rounded(q75)}
    return bands


def _rounded(values: np.ndarray) -> list[float]:
    """Metres to a hundredth of a millimetre: the file keeps what a plot or a table can show."""
    return [round(float(v), 5) for v in values]


def plot_visit_bands(path: Path, bands: dict[str, dict], title: str) -> Path:
    """One panel per run kind: each error's median over the seeds by visit, its interquartile
    range shaded, in cm."""
    fig, axes = plt.subplots(1, len(bands), figsize=(5.2 * len(bands), 3.6), squeeze=False, sharey=True)
    for ax, (kind, band) in zip(axes[0], bands.items()):
        for (column, label), colour in zip(ERRORS.items(), ("tab:blue", "tab:red")):
            visits = np.arange(1, len(band[column]["median"]) + 1)
            ax.fill_between(visits, 100 * np.array(band[column]["q25"]), 100 * np.array(band[column]["q75"]),
                            color=colour, alpha=0.25, lw=0)
            ax.plot(visits, 100 * np.array(band[column]["median"]), color=colour, lw=1.4, label=f"{label}, median")
        ax.set_title(f"{kind}: {band['runs']} seeds (visits reached by fewer where runs ended)", fontsize=8)
        ax.set_xlabel("visit")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("error at the node (cm); shaded: interquartile range")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
