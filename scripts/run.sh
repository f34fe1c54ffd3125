#!/usr/bin/env bash
# The main job on the built-in default: `optimizer study case1`, the paper's case study 1 end to end
# for the baseline and the proposed stage: geometry optimization (eq. 2) -> placement (gamma = 50)
# -> control design -> design point -> FMU -> validation of each FMU by stepping; study.json,
# report.md (the paper's Table 3 next to ours), pictures and both FMUs in out/case1/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/ensure-deps.sh build
cargo build --release -p optimizer
target/release/optimizer study case1 --out out/case1 "$@"
echo "== done: open out/case1/report.md"
