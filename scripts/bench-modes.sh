#!/usr/bin/env bash
# Modal-analysis benchmark at the paper's case-1 point (default mesh): per-stage times cold and
# warm-started (cargo bench), then the whole cold CLI run, process start to JSON.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
cargo bench -p stage-fe --bench modes
cargo build --release -p optimizer --bin optimizer
echo "== cold CLI run: optimizer modes --spec optimizer/specs/case1-proposed.toml --theta 1,1,65.87,1,12.74 --json"
start=$(date +%s.%N)
target/release/optimizer modes --spec optimizer/specs/case1-proposed.toml --theta 1,1,65.87,1,12.74 --json
end=$(date +%s.%N)
echo "wall time: $(echo "$end - $start" | bc) s"
