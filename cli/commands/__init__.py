"""The `twin` subcommands, one module each, imported by name only when that command runs.

``COMMANDS`` gives each command's one-line help in `twin --help`'s order, so that the top-level
help and `--version` need none of the commands' stacks (numba, mujoco, scipy); tests/test_cli.py
checks that it names exactly the modules of this folder. A command module has
``add_arguments(parser)`` and ``run(args) -> int``, and may name ``USER_ERRORS`` (exceptions
that are a user's mistake: one line, exit 2) and ``FAILURES`` (one line, exit 1) beyond
ValueError and OSError (cli/main.py).
"""

COMMANDS = {
    "model": "the robot's model: summary and export",
    "render": "render the robot off-screen to a PNG",
    "design": "the linear design model of the drive loop (§7.2)",
    "list": "list the experiments",
    "run": "run one experiment: metrics.json, plots, recording.rrd, trajectories.csv",
    "sweep": "one experiment over seeds and parameter values, in parallel",
    "view": "open a recording in the Rerun viewer (the web viewer without a display)",
    "bench": "bare mj_step against the full twin",
    "calibrate": "refit the model's unknowns and compare every calibration target",
    "bands": "the Chapter 7 predictions over the fit's confidence region (results/bands.json)",
    "reproduce": "the main job: reproduce the thesis into a report",
}
