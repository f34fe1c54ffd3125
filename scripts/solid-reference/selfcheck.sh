#!/usr/bin/env bash
# Fast (< 60 s) self-check of the CalculiX solid-reference generator against closed forms
# (free-free beam, free square plate, exact stage masses). Needs ccx (Debian: calculix-ccx).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if ! command -v ccx >/dev/null 2>&1; then
  echo "selfcheck: ccx not found (apt-get install calculix-ccx, or bash scripts/ensure-deps.sh)" >&2
  exit 1
fi
exec python3 "$here/selfcheck.py"
