"""A user's own robot logs (calibration/logs.py, `twin calibrate --from-logs`): the format's
checks name the file, the line and the field; logs the twin makes at known parameters, with
noise, give those parameters back inside the fit's intervals."""

from pathlib import Path

import numpy as np
import pytest

from calibration.logs import LogError, fit_logs, read_log, read_logs, record_log
from cli.main import main
from model.params import DEFAULT_PARAMS

GOOD = "# protocol: position-step\n# floor: tile\n# case: 1\ntime_s,command,drive_counts,steer_counts,supply_v\n" + \
    "".join(f"{0.01 * k:.2f},{0 if k < 5 else 1058},{k},0,12.0\n" for k in range(20))


def _write(tmp_path: Path, text: str, name: str = "run.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_well_formed_log_is_read(tmp_path):
    log = read_log(_write(tmp_path, GOOD))
    assert (log.protocol, log.floor, log.case) == ("position-step", "tile", "1")
    assert len(log.time_s) == 20 and log.command[-1] == 1058 and log.drive_counts[3] == 3


@pytest.mark.parametrize("edit, line, field", [
    (lambda t: t.replace("# protocol: position-step\n", ""), 1, "protocol"),
    (lambda t: t.replace("position-step", "zigzag"), 1, "protocol"),
    (lambda t: t.replace("# floor: tile", "# floor: ice"), 2, "floor"),
    (lambda t: t.replace("# case: 1", "# case: 4"), 3, "case"),
    (lambda t: t.replace("supply_v\n", "volts\n"), 4, "columns"),
    (lambda t: t.replace("0.07,1058,7,0,12.0", "0.07,1058,seven,0,12.0"), 12, "drive_counts"),
    (lambda t: t.replace("0.07,1058,7,0,12.0", "0.05,1058,7,0,12.0"), 12, "time_s"),
    (lambda t: t.replace("0.07,1058,7,0,12.0", "0.07,1058,7,0"), 12, "columns"),
    (lambda t: t.replace("0.07,1058,7,0,12.0", "0.07,1058,7,0,-3"), 12, "supply_v"),
    (lambda t: t.replace("0.07,1058,7,0,12.0", "0.07,1058,7,0,nan"), 12, "supply_v"),
])
def test_a_malformed_log_is_one_line_naming_the_file_line_and_field(tmp_path, capsys, edit, line, field):
    path = _write(tmp_path, edit(GOOD))
    with pytest.raises(LogError) as error:
        read_log(path)
    message = str(error.value)
    assert message.startswith(f"{path}:{line}: {field}: ") and "\n" not in message
    assert main(["calibrate", "--from-logs", str(tmp_path), "--quiet"]) == 2  # the command says it in one line
    err = capsys.readouterr().err.strip()
    assert f"{path}:{line}: {field}: " in err and len(err.splitlines()) == 1


def test_a_folder_without_logs_is_refused(tmp_path):
    with pytest.raises(LogError, match="no \\*.csv"):
        read_logs(tmp_path)


TRUTH = {"drive.gearbox_friction_nm": 0.08, "drive.gearbox_breakaway_ratio": 1.5,
         "drive.back_emf_v_s_per_rad": 2.3, "drive.armature_resistance_ohm": 25.0}


@pytest.mark.slow
def test_logs_made_at_known_parameters_give_them_back_inside_the_intervals(tmp_path):
    """Two runs (open loop at full and at 40% PWM) recorded by the twin at TRUTH, a count of noise
    on the counts; the fit from the first guesses determines F_c, K and R and recovers every
    unknown it calls determined inside its interval (the breakaway ratio, seen only in the first
    counts of each run, it may leave undetermined: it must not pretend)."""
    rng = np.random.default_rng(1)
    truth = DEFAULT_PARAMS.with_changes(drive={k.split(".")[1]: v for k, v in TRUTH.items()})
    for name, protocol, case, seconds, level in (("full", "open-loop", "", 0.8, 100), ("part", "open-loop", "", 1.0, 40)):
        t = np.round(np.arange(0.0, seconds, 0.01), 4)
        record_log(tmp_path / f"{name}.csv", truth, protocol, "tile", case, t, np.where(t >= 0.05, level, 0), 12.0,
                   1.0, rng)
    fit = fit_logs(read_logs(tmp_path), DEFAULT_PARAMS)
    determined = [k for k, u in enumerate(fit.unknowns)
                  if np.isfinite(fit.half_widths[k]) and fit.half_widths[k] < 0.5 * fit.values[u.key]]
    keys = {fit.unknowns[k].key for k in determined}
    assert {"drive.gearbox_friction_nm", "drive.back_emf_v_s_per_rad", "drive.armature_resistance_ohm"} <= keys
    for k in determined:
        key = fit.unknowns[k].key
        assert abs(fit.values[key] - TRUTH[key]) <= fit.half_widths[k], (key, fit.values[key], fit.half_widths[k])


def test_a_parameter_file_is_loaded_by_the_api_and_twin_run_and_a_floor_change_refused(tmp_path, monkeypatch):
    """`--from-logs --write FILE` writes model/fitted.py's format; twin.api.load_params and
    `twin run --params FILE` take its drive values; a file whose floor values differ says how."""
    import cli.commands.run as run_command
    from model.fitted import FITTED, FittedFileError, write_fitted
    from twin.api import load_params

    mine = tmp_path / "robot.json"
    write_fitted(dict(FITTED) | {"drive.gearbox_friction_nm": 0.0777, "drive.back_emf_v_s_per_rad": 2.2}, mine)
    params = load_params(mine)
    assert params.drive.gearbox_friction_nm == 0.0777 and params.drive.back_emf_v_s_per_rad == 2.2
    seen = {}

    def run_experiment(name, out, **kw):
        seen.update(kw)
        out.mkdir(parents=True)
        (out / run_command.MARKER).write_text('{"recording": "complete"}')

    monkeypatch.setattr(run_command, "run_experiment", run_experiment)
    assert main(["run", "step-response", "--params", str(mine), "--set", "drive.back_emf_v_s_per_rad=2.3",
                 "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert "drive.gearbox_friction_nm=0.0777" in seen["overrides"]
    assert "drive.back_emf_v_s_per_rad=2.3" in seen["overrides"]  # --set wins
    assert not any(o.startswith("drive.back_emf_v_s_per_rad=2.2") for o in seen["overrides"])
    write_fitted(dict(FITTED) | {"floor.tile.spin_m": 0.02}, mine)
    with pytest.raises(FittedFileError, match="TWIN_FITTED_FILE"):
        load_params(mine)
