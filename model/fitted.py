"""The fitted values of the model's unknowns (calibration/targets.py), in ``fitted.json``: the
one place `twin calibrate --write` writes them and the parameter set reads them.

The parameter set reads the package's own ``model/fitted.json``, or the file named by the
environment variable ``TWIN_FITTED_FILE`` (a user's own fit, written by ``twin calibrate
--write FILE``). ``--write`` without a file writes ``model/fitted.json`` only in a source
checkout (the project's ``pyproject.toml`` beside the packages): an installed package is never
written to (:func:`default_write_path`). The same file is a run's parameter file (`twin run
--params FILE`, ``twin.api.load_params``; `twin calibrate --from-logs DIR --write FILE` writes one).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

PACKAGE_FITTED_FILE = Path(__file__).with_name("fitted.json")
FITTED_FILE_VARIABLE = "TWIN_FITTED_FILE"
FITTED_FILE = Path(os.environ[FITTED_FILE_VARIABLE]) if os.environ.get(FITTED_FILE_VARIABLE) else PACKAGE_FITTED_FILE
FITTED_KEYS = ("drive.gearbox_friction_nm", "drive.gearbox_breakaway_ratio", "drive.back_emf_v_s_per_rad", "drive.armature_resistance_ohm",
               "floor.tile.spin_m")


class FittedFileError(ValueError):
    """A fitted-values file that cannot be read or written (the message says why, in one line)."""


def load_fitted(path: Path = FITTED_FILE) -> dict[str, float]:
    try:
        values = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise FittedFileError(f"cannot read the fitted values from {path}: {error}") from None
    if not isinstance(values, dict):
        raise FittedFileError(f"{path} is not a fitted-values file (a JSON object of {', '.join(FITTED_KEYS)})")
    missing = [k for k in FITTED_KEYS if not isinstance(values.get(k), (int, float))]
    if missing:
        raise FittedFileError(f"{path} lacks the fitted value(s) {missing}: run `twin calibrate --write`")
    return {k: float(values[k]) for k in FITTED_KEYS}


def source_checkout() -> Path | None:
    """The project's checkout the package runs from, or None for an installed package."""
    root = PACKAGE_FITTED_FILE.parent.parent
    return root if (root / "pyproject.toml").is_file() and (root / "model" / "params.py").is_file() else None


def default_write_path() -> Path:
    """Where `twin calibrate --write` writes without a file named: ``model/fitted.json`` of a
    source checkout; an installed package refuses (FittedFileError: name a file)."""
    if source_checkout() is None:
        raise FittedFileError(f"--write without a file would change the installed package ({PACKAGE_FITTED_FILE}); "
                              f"name a file (--write FILE) and use it with {FITTED_FILE_VARIABLE}=FILE")
    return PACKAGE_FITTED_FILE


def write_fitted(values: dict[str, float], path: Path = PACKAGE_FITTED_FILE) -> None:
    """Replace the fitted values (all of them, rounded to 6 significant figures)."""
    missing = [k for k in FITTED_KEYS if k not in values]
    if missing:
        raise ValueError(f"the fit gave no value for {missing}")
    try:
        about = json.loads(path.read_text()).get("_about", "") if path.exists() else ""
    except (OSError, ValueError, AttributeError):
        about = ""
    payload = {"_about": about, **{k: float(f"{values[k]:.6g}") for k in FITTED_KEYS}}
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(json.dumps(payload, indent=2, sort_keys=True) + "\n")
        tmp.replace(path)
    except OSError as error:
        tmp.unlink(missing_ok=True)
        raise FittedFileError(f"cannot write the fitted values to {path}: {error.strerror}") from None


def drive_values(path: Path) -> dict[str, float]:
    """A parameter file's drive values (``drive.*``: `twin run --params FILE`, twin.api.load_params);
    its floor values must be the running set's (the floors are built at start-up: to change them,
    start with TWIN_FITTED_FILE=FILE), else FittedFileError."""
    values = load_fitted(path)
    differs = [k for k in FITTED_KEYS if not k.startswith("drive.") and
               not math.isclose(values[k], FITTED[k], rel_tol=1e-6)]
    if differs:
        raise FittedFileError(f"{path}: {', '.join(differs)} differ from the running set's; the floors are built at "
                              f"start-up: run with {FITTED_FILE_VARIABLE}={path} instead")
    return {k: v for k, v in values.items() if k.startswith("drive.")}


FITTED = load_fitted()
