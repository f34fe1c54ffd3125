#!/usr/bin/env bash
# Wall time of the omega_high sweep on the single-node Slurm (scripts/slurm-local.sh) against the
# same split in one process (`--jobs N`) and the unsplit warm-started chain:
#
#   bash scripts/bench-sweep-slurm.sh [SPEC] [TASKS]     # defaults: case2-proposed (31 points), 2
#
# Slurm: TASKS array tasks of one CPU, `--segments TASKS`; one process: `--segments TASKS --jobs
# TASKS`; chain: one warm-started chain (skip with NO_CHAIN=1). Results in out/bench-sweep-slurm/.
# Build first: cargo build --release -p optimizer --bin optimizer.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
spec=${1:-optimizer/specs/case2-proposed.toml}
tasks=${2:-2}
bin=${OPTIMIZER:-$root/target/release/optimizer}
out=$root/out/bench-sweep-slurm
rm -rf "$out"
mkdir -p "$out"
export SLURM_LOCAL_DIR=${SLURM_LOCAL_DIR:-/tmp/stage-slurm-bench}
bash scripts/slurm-local.sh start
trap 'bash scripts/slurm-local.sh stop' EXIT
eval "$(bash scripts/slurm-local.sh env)"

now() { date +%s.%N; }
t0=$(now)
SWEEP_CPUS_PER_TASK=1 OPTIMIZER=$bin bash scripts/sweep-slurm.sh submit "$spec" "$out/slurm" "$tasks" --segments "$tasks"
# shellcheck disable=SC1091
. "$out/slurm/slurm-jobs.txt"
while :; do
    state=$(scontrol show job "$merge" | grep -o 'JobState=[A-Z_]*' | cut -d= -f2)
    case $state in COMPLETED | FAILED | CANCELLED | TIMEOUT) break ;; esac
    sleep 1
done
t1=$(now)
slurm_s=$(awk "BEGIN { print $t1 - $t0 }")
echo "slurm: merge job $state, $slurm_s s from submission to merged"

t0=$(now)
"$bin" sweep --spec "$spec" --out "$out/jobs" --segments "$tasks" --jobs "$tasks" >"$out/jobs.log" 2>&1
jobs_s=$(awk "BEGIN { print $(now) - $t0 }")
echo "one process --segments $tasks --jobs $tasks: $jobs_s s"
chain_s=skipped
if [ "${NO_CHAIN:-0}" != 1 ]; then
    t0=$(now)
    "$bin" sweep --spec "$spec" --out "$out/chain" >"$out/chain.log" 2>&1
    chain_s=$(awk "BEGIN { print $(now) - $t0 }")
    echo "one process, one warm chain: $chain_s s"
fi
cat "$out/slurm/merged/merge-report.txt"
python3 - "$out" <<'EOF'
import json, sys, os
out = sys.argv[1]
def load(d):
    p = os.path.join(out, d, "sweep.jsonl")
    return {r["index"]: r for r in map(json.loads, open(p))} if os.path.exists(p) else {}
slurm, jobs, chain = load("slurm/merged"), load("jobs"), load("chain")
same = all({k: v for k, v in slurm[i].items() if k != "seconds"} == {k: v for k, v in jobs[i].items() if k != "seconds"} for i in slurm)
print(f"slurm merged == one process (all fields but seconds): {same and len(slurm) == len(jobs)}")
if chain:
    rel = max(abs(slurm[i]["mass_kg"] - chain[i]["mass_kg"]) / chain[i]["mass_kg"] for i in chain)
    dth = max(max(abs(a - b) for a, b in zip(slurm[i]["theta_mm"], chain[i]["theta_mm"])) for i in chain)
    fe = lambda rs: sum(r["fe_evaluations"] for r in rs.values())
    print(f"segmented vs chain: max relative mass difference {rel:.2e}, max theta difference {dth:.3f} mm; FE evaluations {fe(slurm)} vs {fe(chain)}")
EOF
