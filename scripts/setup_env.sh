#!/usr/bin/env bash
# Create the project's virtual environment in .venv when it is missing (or stale), then
# print its python. Used by scripts/reproduce.sh and scripts/test.sh; needs only Python 3.11.
# It installs the test tools, Ray (the `cluster` extra, so the Ray backend is tested too) and
# pyarrow (the `parquet` extra) and mujoco.sysid's packages (the `sysid` extra: twin calibrate's fit), then compiles the twin's numba kernels once (twin/warmup.py,
# about a minute, into the user's cache folder) so that the first run starts at once. pip's own
# output (its notices and build warnings) goes to .venv/pip-install.log, shown only if it fails.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
stamp="$venv/.installed-from"
want="$(sha256sum "$root/pyproject.toml" | cut -d' ' -f1)"
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    py="${PYTHON:-$(command -v python3.11 || command -v python3)}"
    echo "setting up $venv with $py ..." >&2
    "$py" -m venv "$venv"
    log="$venv/pip-install.log"
    if ! { "$venv/bin/python" -m pip install --quiet --upgrade pip &&
           "$venv/bin/python" -m pip install --quiet -e "$root[test,cluster,parquet,sysid]"; } >"$log" 2>&1; then
        cat "$log" >&2
        echo "setting up $venv failed (pip's output above, and in $log)" >&2
        exit 1
    fi
    (cd "$root" && "$venv/bin/python" -m twin.warmup --if-cold) >&2
    echo "$want" > "$stamp"
fi
echo "$venv/bin/python"
