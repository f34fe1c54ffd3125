#!/usr/bin/env bash
# Geometry-optimization benchmark (issue 16): the case-1 baseline (the far start, 2.6 kg) with and
# without the coarse start, alternated in one run; prints wall time, FE evaluations and the optimum.
#
#   bash scripts/bench-optimize.sh [SPEC] [REPEATS]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
spec=${1:-optimizer/specs/case1-baseline.toml}
repeats=${2:-2}
cargo build --release -p optimizer --bin optimizer
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for _ in $(seq "$repeats"); do
  for mode in coarse-start single-level; do
    flag=""
    [ "$mode" = single-level ] && flag="--no-coarse-start"
    start=$(date +%s.%N)
    target/release/optimizer optimize --spec "$spec" --json $flag > /tmp/bench-optimize.json
    end=$(date +%s.%N)
    python3 - "$mode" "$start" "$end" /tmp/bench-optimize.json <<'PY'
import json, sys
mode, start, end, path = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
r = json.load(open(path))
coarse = r.get("coarse")
split = f" ({coarse['fe_evaluations']} coarse)" if coarse else ""
print(f"{mode:<13} wall {end - start:6.1f} s, {r['fe_evaluations']:>3} FE evaluations{split}, "
      f"{r['optimum']['mass_kg']:.4f} kg, own-mesh margins {[round(m, 4) for m in r['optimum']['margins']]}")
PY
  done
done
