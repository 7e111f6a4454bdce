"""The package keeps its writes out of itself: the compiled code's cache in the user's cache
folder (one line before a cold compile), the optional extras named when they are missing."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import controllers.compiled as compiled

ROOT = Path(__file__).resolve().parent.parent


def import_compiled(xdg: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(XDG_CACHE_HOME=str(xdg), PYTHONPATH=str(ROOT))
    code = "import os, controllers.compiled; print(os.environ['NUMBA_CACHE_DIR'])"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120,
                          check=True)


def test_the_compiled_cache_is_in_the_users_cache_folder_and_a_cold_one_says_so(tmp_path):
    done = import_compiled(tmp_path)
    here = tmp_path / "durham-synchro-twin" / "numba" / compiled.source_digest()
    assert Path(done.stdout.strip()) == here and here.is_dir()
    assert compiled.COLD_CACHE_NOTE in done.stderr
    (here / "some_module").mkdir()
    (here / "some_module" / "kernel.advance-1.py311.nbi").write_bytes(b"")  # what numba leaves once compiled
    assert compiled.COLD_CACHE_NOTE not in import_compiled(tmp_path).stderr
    assert not done.stdout.startswith(str(ROOT))  # never beside the packages


def test_the_cache_keeps_the_most_recently_used_digests(tmp_path):
    root = tmp_path / "durham-synchro-twin" / "numba"
    for age in range(6):
        old = root / f"old{age}"
        old.mkdir(parents=True)
        os.utime(old, (1_000_000 + age, 1_000_000 + age))
    import_compiled(tmp_path)
    kept = sorted(p.name for p in root.iterdir())
    assert kept == sorted([compiled.source_digest(), "old3", "old4", "old5"])
    assert len(kept) == compiled.KEPT_DIGESTS


def test_a_sweep_without_pyarrow_writes_its_csv_and_names_the_extra(tmp_path, monkeypatch, capsys):
    from experiments.sweep import PARQUET_MISSING, plan_sweep, write_tables

    plan = plan_sweep("step-response", seeds=[0, 1])
    rows = [{"run": spec.key, "experiment": spec.experiment, "seed": spec.seed, "status": "complete", "error": "",
             "overshoot": 0.25 + spec.seed} for spec in plan.specs]
    write_tables(tmp_path, rows, plan)
    assert (tmp_path / "runs.parquet").exists()  # with the extra (the test set-up installs it)
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # as if the extra were not installed
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    write_tables(tmp_path, rows, plan)
    assert (tmp_path / "runs.csv").read_text().count("\n") == 3
    assert not (tmp_path / "runs.parquet").exists()  # no stale copy beside a newer csv
    assert capsys.readouterr().err.strip() == PARQUET_MISSING
    assert "pip install '.[parquet]'" in PARQUET_MISSING


def test_the_readme_tool_reads_the_checkout_it_is_run_in_not_the_installed_package(tmp_path):
    def check(cwd: Path) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "reports.readme", "--check"], cwd=cwd, capture_output=True,
                              text=True, timeout=120, env=dict(os.environ, PYTHONPATH=str(ROOT)))

    assert check(ROOT).returncode == 0
    copy = tmp_path / "checkout"
    (copy / "results").mkdir(parents=True)
    for name in ("README.md", "results/summary.json", "results/distributions.json", "results/bands.json"):
        (copy / name).write_text((ROOT / name).read_text())
    assert check(copy).returncode == 0
    readme = copy / "README.md"
    readme.write_text(readme.read_text().replace("<!-- end table -->", "| stale |\n<!-- end table -->", 1))
    assert check(copy).returncode == 1  # the checkout's own README was read, not the package's
    elsewhere = check(tmp_path)
    assert elsewhere.returncode == 2
    assert "results/summary.json" in elsewhere.stderr and "checkout" in elsewhere.stderr
    assert "Traceback" not in elsewhere.stderr and str(ROOT) not in elsewhere.stderr


def test_a_users_fitted_file_is_what_the_parameter_set_reads(tmp_path):
    import json

    from model.fitted import FITTED, write_fitted

    mine = tmp_path / "my_fit.json"
    write_fitted({**FITTED, "drive.gearbox_friction_nm": 0.0875}, mine)
    code = "from model.params import DEFAULT_PARAMS; print(DEFAULT_PARAMS.drive.gearbox_friction_nm)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT), TWIN_FITTED_FILE=str(mine)))
    assert float(done.stdout) == 0.0875 != FITTED["drive.gearbox_friction_nm"]
    assert json.loads(mine.read_text())["drive.gearbox_friction_nm"] == 0.0875


def test_write_without_a_file_changes_only_a_source_checkout(monkeypatch):
    import pytest

    import model.fitted as fitted

    assert fitted.source_checkout() == ROOT
    assert fitted.default_write_path() == ROOT / "model" / "fitted.json"
    monkeypatch.setattr(fitted, "source_checkout", lambda: None)  # as installed into site-packages
    with pytest.raises(fitted.FittedFileError, match=r"name a file \(--write FILE\) and use it with TWIN_FITTED_FILE"):
        fitted.default_write_path()


def test_calibrate_write_goes_to_a_named_file_and_refuses_the_installed_package_before_fitting(
        tmp_path, monkeypatch, capsys):
    import cli.commands.calibrate as calibrate
    import model.fitted as fitted
    from cli.main import main

    fits = []
    monkeypatch.setattr(calibrate, "check_all", lambda **kwargs: fits.append(kwargs) or ([], dict(fitted.FITTED), {}))
    monkeypatch.setattr(calibrate, "format_results", lambda results, values, intervals=None: "targets")
    mine = tmp_path / "mine.json"
    assert main(["calibrate", "--quiet", "--write", str(mine)]) == 0
    assert fitted.load_fitted(mine) == fitted.FITTED and len(fits) == 1
    assert f"TWIN_FITTED_FILE={mine}" in capsys.readouterr().err
    monkeypatch.setattr(fitted, "source_checkout", lambda: None)  # as installed into site-packages
    assert main(["calibrate", "--quiet", "--write"]) == 2
    assert "name a file (--write FILE)" in capsys.readouterr().err
    assert main(["calibrate", "--quiet", "--write", str(tmp_path / "no" / "such" / "folder.json")]) == 2
    assert len(fits) == 1  # refused before any fit ran


def test_write_without_a_file_means_the_source_tree_even_after_the_command_is_loaded_again(monkeypatch, tmp_path):
    """`--write` with no FILE is a marker compared by value: compared by identity it stopped
    matching once the command's module was loaded again, and the fitted values went to a file
    named "<object object at 0x...>" in the working folder."""
    import importlib

    import cli.commands.calibrate as calibrate

    marker = calibrate._SOURCE_TREE
    importlib.reload(calibrate)
    monkeypatch.setattr(calibrate, "default_write_path", lambda: tmp_path / "fitted.json")
    assert calibrate.write_target(marker) == tmp_path / "fitted.json"


def test_a_failed_set_up_shows_pip_s_output_and_says_so(tmp_path):
    """The set-up keeps pip's notices out of the way (in .venv/pip-install.log) but shows them,
    and says where they are, when the install fails."""
    import shutil

    root = Path(__file__).resolve().parents[1]
    (tmp_path / "scripts").mkdir()
    shutil.copy(root / "scripts" / "setup_env.sh", tmp_path / "scripts")
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "x"\nversion = "0"\n'
                                             'dependencies = ["no-such-package-of-this-name==9"]\n')
    done = subprocess.run(["bash", str(tmp_path / "scripts" / "setup_env.sh")], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 1 and done.stdout == ""
    assert "no-such-package-of-this-name" in done.stderr
    assert done.stderr.rstrip().endswith(f"failed (pip's output above, and in {tmp_path}/.venv/pip-install.log)")
