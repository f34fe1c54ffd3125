#!/usr/bin/env bash
# Modal-analysis benchmark: whole stage vs quarter models side by side (cargo bench: case-1 point
# and case-2 proposed, cold and warm, peak memory, ratios), then the whole cold CLI run, process
# start to JSON, both ways (median of 5, peak memory from /usr/bin/time when present).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
cargo bench -p stage-fe --bench modes
cargo build --release -p optimizer --bin optimizer
cli="target/release/optimizer modes --spec optimizer/specs/case1-proposed.toml --theta 1,1,65.87,1,12.74 --json"
for model in "" "--full"; do
  times=()
  for _ in 1 2 3 4 5; do
    start=$(date +%s.%N)
    if [ -x /usr/bin/time ]; then
      /usr/bin/time -f "%M" -o /tmp/bench-modes-rss $cli $model > /dev/null
    else
      $cli $model > /dev/null
    fi
    end=$(date +%s.%N)
    times+=("$(echo "$end - $start" | bc)")
  done
  median=$(printf '%s\n' "${times[@]}" | sort -n | sed -n 3p)
  rss=""
  [ -f /tmp/bench-modes-rss ] && rss=", peak memory $(( $(tail -1 /tmp/bench-modes-rss) / 1024 )) MB"
  echo "== cold CLI run ($cli ${model:-(quarter models)}): median wall time ${median} s of 5${rss}"
done
