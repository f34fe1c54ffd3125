#!/usr/bin/env bash
# Benchmark of the control re-ranking (issue 16): the pruned evaluation against the evaluation of
# every candidate in full (the code before), same run, same modal result, results checked equal.
#
#   bash scripts/bench-rerank.sh [SPEC] [THETA] [REPEATS] [TARGETS]
#
# Defaults: case-2 proposed at its 300 Hz sweep optimum, 3 repeats, targets 120,150 Hz.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1}
cargo build --release -p optimizer --example bench_rerank
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
target/release/examples/bench_rerank "$@"
