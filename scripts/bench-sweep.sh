#!/usr/bin/env bash
# The case-2 omega_high sweep benchmark: wall time of the full sweep (spec [sweep]: 600 -> 300 Hz,
# 10 Hz steps, 31 points) warm-started, and FE evaluations per point with and without warm start.
#
#   bash scripts/bench-sweep.sh [OUT]          # OUT defaults to out/bench-sweep (replaced)
#
# COLD_TO=HZ limits the cold (no warm start) reference sweep to 600 -> HZ (default: the full range);
# JOBS=N passes --jobs (one chain: a single sweep is sequential by nature, each point starts from the
# previous optimum).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
spec=optimizer/specs/case2-proposed.toml
out=${1:-out/bench-sweep}
cargo build --release -p optimizer --bin optimizer
bin=target/release/optimizer
rm -rf "$out/warm" "$out/cold"
mkdir -p "$out"

timed_sweep() { # label, dir, extra args...
    local label=$1 dir=$2
    shift 2
    local start end
    start=$(date +%s.%N)
    "$bin" sweep --spec "$spec" --out "$dir" --jobs "${JOBS:-1}" "$@" >"$dir.txt"
    end=$(date +%s.%N)
    echo "$label: wall time $(echo "$end - $start" | bc) s ($(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg))"
}

echo "== warm-started sweep (each point starts at the previous optimum)"
timed_sweep warm "$out/warm"
cold_args=()
if [ -n "${COLD_TO:-}" ]; then cold_args=(--from 600 --to "$COLD_TO" --step 10); fi
echo "== cold sweep (every point starts at the spec's theta_p)"
timed_sweep cold "$out/cold" --no-warm-start "${cold_args[@]}"

python3 - "$out/warm/sweep.jsonl" "$out/cold/sweep.jsonl" <<'PY'
import json, statistics, sys

def load(path):
    with open(path) as f:
        return {round(r["omega_high_hz"], 6): r for r in map(json.loads, f)}

warm, cold = load(sys.argv[1]), load(sys.argv[2])
ok = lambda r: "mass_kg" in r
def fe_stats(records):
    fe = [r["fe_evaluations"] for r in records if ok(r)]
    if not fe:
        return "no designs"
    return f"mean {statistics.mean(fe):.1f}, median {statistics.median(fe):g}, max {max(fe)}, total {sum(fe)} over {len(fe)} points"
print(f"FE evaluations per point, warm start: {fe_stats(warm.values())}")
print(f"FE evaluations per point, cold start: {fe_stats(cold.values())}")
common = [w for w in warm if w in cold and ok(warm[w]) and ok(cold[w])]
if common:
    print(f"  on the {len(common)} common points: warm {sum(warm[w]['fe_evaluations'] for w in common)}, "
          f"cold {sum(cold[w]['fe_evaluations'] for w in common)} FE evaluations")
print("seconds per point (warm): " + ", ".join(f"{warm[w]['seconds']:.1f}" for w in warm if ok(warm[w])))
print("omega_high [Hz]  mass warm [kg]  mass cold [kg]  f1 [Hz]  f2 [Hz]  min bandwidth [Hz]  max|S|")
for w, r in sorted(warm.items(), reverse=True):
    c = cold.get(w)
    cm = f"{c['mass_kg']:.4f}" if c and ok(c) else "-"
    if ok(r):
        bw = min(ch["bandwidth_hz"] for ch in r["channels"].values())
        s = max(ch["max_sensitivity"] for ch in r["channels"].values())
        print(f"{w:15.1f}  {r['mass_kg']:14.4f}  {cm:>14}  {r['flexible_hz'][0]:7.1f}  {r['flexible_hz'][1]:7.1f}  {bw:18.1f}  {s:6.2f}")
    else:
        print(f"{w:15.1f}  failed: {r.get('error', '')[:80]}")
PY
