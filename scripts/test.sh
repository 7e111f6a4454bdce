#!/usr/bin/env bash
# The test suite: headless (MUJOCO_GL=egl), sets up .venv when missing. Extra arguments go to pytest.
# The browser test (tests/test_viewer.py) drives the system's Chromium through Playwright: run as
# root with apt-get (CI's fresh machine), this installs Debian's chromium when it is missing.
# Playwright's own browser download (`playwright install`) is never used.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ ! -x /usr/bin/chromium ] && [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    echo "installing chromium for the browser test (apt-get install chromium) ..." >&2
    { apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; } \
        >/dev/null 2>&1 || echo "chromium could not be installed: the browser test will say so" >&2
fi
py="$("$root/scripts/setup_env.sh")"
cd "$root"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
set +e
"$py" -m pytest "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests: failing" >&2
    exit 1
fi
exit "$rc"
