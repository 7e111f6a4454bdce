#!/usr/bin/env bash
# The main job on sensible defaults: sets up .venv when missing, then writes everything into
# ./results (override with an argument). Extra arguments after the folder go to `twin reproduce`.
# The committed results/ is the README's source, so the script says it means to rewrite it
# (`--update-committed`); `twin reproduce` alone refuses to.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="$("$root/scripts/setup_env.sh")"
cd "$root"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
out="${1:-results}"
shift || true
committed=()
if [ "$(realpath -m "$out")" = "$root/results" ]; then
    committed=(--update-committed)
fi
exec "$py" -m cli reproduce --out "$out" "${committed[@]}" "$@"
