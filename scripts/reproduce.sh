#!/usr/bin/env bash
# The main job on sensible defaults: sets up .venv when missing, then writes everything into
# ./results (override with an argument). Extra arguments after the folder go to `twin reproduce`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="$("$root/scripts/setup_env.sh")"
cd "$root"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
out="${1:-results}"
shift || true
exec "$py" -m cli reproduce --out "$out" "$@"
