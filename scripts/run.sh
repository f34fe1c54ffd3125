#!/usr/bin/env bash
# The main job on the built-in default: the case-1 proposed stage at the paper's geometry
# (theta_p = [1, 1, 65.87, 1, 12.74] mm) through the whole chain:
# FE modes (+ ParaView file and mode pictures) -> placement (gamma = 50) -> control design ->
# design point -> FMU -> validation of the FMU by stepping. Outputs in out/case1/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
SKIP_PYTHON=1 bash scripts/ensure-deps.sh
cargo build --release -p optimizer
bin=target/release/optimizer
spec=optimizer/specs/case1-proposed.toml
out=out/case1
mkdir -p "$out"
echo "== modal analysis"
"$bin" modes --spec "$spec" --vtk "$out/modes.vtu" --plot "$out/modes"
echo "== placement (gamma sweep pictures)"
"$bin" place --spec "$spec" --sweep 0,1,5,10,20,50,100 --out "$out/placement"
echo "== control design"
"$bin" control --spec "$spec" --out "$out/control"
echo "== FMU export and validation"
"$bin" export-fmu "$out/control/design-point.json" -o "$out/case1-proposed.fmu"
"$bin" validate-fmu "$out/case1-proposed.fmu"
echo "== done: results in $out/"
