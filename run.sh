#!/usr/bin/env bash
# Installs what is missing, builds (Release) and runs the default scene: the in-vacuo breathing
# mode of the paper's shell (R = 50, h = 10). Prints the measured and the analytic (Eq. B23)
# breathing frequency, the relative error and the wall time.
#   ./run.sh                          default scene, output in runs/breathing_vacuo
#   ./run.sh SCENE.textproto [ARGS]   any scene; ARGS go to `scripts/lbmlsm run`
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
scene="${1:-scenarios/breathing_vacuo.textproto}"
[ $# -gt 0 ] && shift
name="$(basename "$scene" .textproto)"
exec /usr/bin/python3 scripts/lbmlsm run "$scene" --out "runs/$name" "$@"
