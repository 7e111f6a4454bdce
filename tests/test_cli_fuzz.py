"""A fuzz of the command line's arguments (issue 18): any mix of commands, options and bad
values ends in an exit code and at most a line or two on stderr, never a traceback. Every
generated command line carries at least one bad option value, so none starts a long run."""

import contextlib
import io
import os
import tempfile

from hypothesis import given, settings
from hypothesis import strategies as st

from cli.main import main

BAD_VALUES = ["-1", "0", "nan", "inf", "1e9", "", "x", "-", "1.5", "/nonexistent/dir/x", "true", "7", "é"]
OPTIONS = {
    ("model", "info"): ["--arena", "--floor"],
    ("model", "export"): ["--floor"],  # with --out as well: any name can be a folder
    ("render",): ["--out", "--arena", "--floor", "--view", "--width", "--height"],
    ("design",): ["--case", "--root-locus"],
    ("run", "magnetometer"): ["--seed", "--out"],
    ("run", "no-such-experiment"): ["--seed"],
    ("bench",): ["--seconds", "--rounds"],
    ("reproduce",): ["--jobs", "--chapter", "--seeds", "--points"],
    ("view",): [],
    ("calibrate",): ["--bogus"],
}


@st.composite
def command_lines(draw) -> list[str]:
    command = draw(st.sampled_from(sorted(OPTIONS)))
    argv = list(command) + (["--out", "exported"] if command == ("model", "export") else [])
    options = OPTIONS[command]
    if not options:
        return argv + [draw(st.sampled_from(BAD_VALUES))]
    for option in draw(st.lists(st.sampled_from(options), min_size=1, max_size=3)):
        argv += [option, draw(st.sampled_from(BAD_VALUES))]
    if command == ("run", "magnetometer"):
        argv += ["--seed", draw(st.sampled_from(["-1", "x", "1.5", "", "nan"]))]  # always a bad seed: no run
    if command == ("reproduce",):
        argv += ["--jobs", draw(st.sampled_from(["0", "-1", "x", ""]))]
    if command == ("bench",):
        argv += ["--seconds", draw(st.sampled_from(["0", "-1", "nan", "inf", "1e9", "x"]))]
    return argv


@settings(max_examples=120, deadline=None)
@given(argv=command_lines())
def test_no_command_line_ends_in_a_traceback(argv):
    err = io.StringIO()
    with tempfile.TemporaryDirectory() as folder, contextlib.chdir(folder), contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exit_:  # argparse's own usage errors
            code = exit_.code
        left = os.listdir(folder)
    text = err.getvalue()
    assert "Traceback" not in text, (argv, text)
    assert isinstance(code, int) and code != 0, (argv, text)
    assert len([line for line in text.splitlines() if line.startswith("twin")]) <= 1, (argv, text)
    assert left == [], (argv, left)  # a refused command writes nothing
