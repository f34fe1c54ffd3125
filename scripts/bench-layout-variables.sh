#!/usr/bin/env bash
# Sensitivity cost against the number of design variables (issue 28): the case-1 ground structure
# with 5 and with 43 free variables on the same analysis, interleaved; prints the medians and
# their ratio. ELEMENT_SIZE_MM=8 for a quicker run.
#
#   bash scripts/bench-layout-variables.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -p stage-codesign --bench layout_variables
