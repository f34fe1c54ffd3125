#!/usr/bin/env bash
# The whole test suite: installs what it needs, then runs every Rust test (unit, integration,
# external fmpy checks, which find the venv through FMPY_PYTHON), after the CalculiX solid-reference
# generator's self-check (scripts/solid-reference/selfcheck.sh, < 60 s).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/ensure-deps.sh
bash scripts/solid-reference/selfcheck.sh
export FMPY_PYTHON="$root/.venv/bin/python"
cargo build --workspace --release
cargo test --workspace --release -- --test-threads=2
