"""The fitted values of the model's unknowns (calibration/targets.py), in ``fitted.json``: the
one place `twin calibrate --write` writes them and the parameter set reads them."""

from __future__ import annotations

import json
from pathlib import Path

FITTED_FILE = Path(__file__).with_name("fitted.json")
FITTED_KEYS = ("drive.gearbox_friction_nm", "drive.gearbox_breakaway_ratio", "drive.back_emf_v_s_per_rad", "drive.armature_resistance_ohm",
               "floor.tile.spin_m")


def load_fitted(path: Path = FITTED_FILE) -> dict[str, float]:
    values = json.loads(path.read_text())
    missing = [k for k in FITTED_KEYS if not isinstance(values.get(k), (int, float))]
    if missing:
        raise ValueError(f"{path} lacks the fitted value(s) {missing}: run `twin calibrate --write`")
    return {k: float(values[k]) for k in FITTED_KEYS}


def write_fitted(values: dict[str, float], path: Path = FITTED_FILE) -> None:
    """Replace the fitted values (all of them, rounded to 6 significant figures)."""
    missing = [k for k in FITTED_KEYS if k not in values]
    if missing:
        raise ValueError(f"the fit gave no value for {missing}")
    about = json.loads(path.read_text()).get("_about", "") if path.exists() else ""
    payload = {"_about": about, **{k: float(f"{values[k]:.6g}") for k in FITTED_KEYS}}
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(payload, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)


FITTED = load_fitted()
