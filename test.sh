#!/usr/bin/env bash
# Installs what is missing, builds (Release) and runs the whole test suite with ctest.
#   ./test.sh                 everything
#   ./test.sh -L solid        ctest arguments are passed through (labels: common solid analysis
#                             fluid coupler integration)
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
exec ctest --test-dir "$LBMLSM_BUILD_DIR" --output-on-failure --timeout 600 "$@"
