#!/usr/bin/env bash
# Benchmark of `optimizer study`: wall time and FE evaluations of each study (issue target:
# case1 under 1 minute on 2 cores). Usage: bash scripts/bench-study.sh [case1 case2 ...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
cargo build --release -p optimizer
cases=("$@")
[ ${#cases[@]} -eq 0 ] && cases=(case1 case2)
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for case in "${cases[@]}"; do
  out=$(mktemp -d)
  start=$(date +%s.%N)
  target/release/optimizer study "$case" --out "$out" --json > "$out/stdout.json"
  end=$(date +%s.%N)
  python3 - "$case" "$start" "$end" "$out/stdout.json" <<'PY'
import json, sys
case, start, end, path = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
s = json.load(open(path))
print(f"{case}: wall {end - start:.1f} s (process start to study.json), {s['fe_evaluations']} FE evaluations, "
      f"weight reduction {100 * s['weight_reduction']:.1f}%")
for role, d in sorted(s["designs"].items()):
    print(f"  {role:<9} {d['fe_evaluations']:>3} FE evaluations, optimization {d['optimization_seconds']:.1f} s, "
          f"chain {d['seconds']:.1f} s, {d['mass_kg']:.4f} kg")
print("  claims hold:", all(c["holds"] for c in s["claims"]))
PY
  rm -rf "$out"
done
