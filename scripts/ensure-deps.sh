#!/usr/bin/env bash
# Installs what the project needs on a fresh Debian machine (idempotent, quiet when all is there).
# `ensure-deps.sh build` installs only what the build needs (the main job, scripts/run.sh):
# - liblapack-dev, libblas-dev: clarabel's PSD cone (actuator/sensor placement bound).
# Without an argument (the test suite, scripts/test.sh) also:
# - calculix-ccx: the external solid reference (scripts/solid-reference, its self-check in scripts/test.sh);
# - a Python venv at .venv with fmpy (the external checks of exported FMUs) and pythonfmu (builds
#   the third-party FMU corpus of tests/tests/third_party.rs; its wheel ships the prebuilt FMU
#   binaries, so no C toolchain is needed) and python-control (the independent reference of the
#   coupled sampled loop, tests/tests/python_control.rs);
# - munge, slurmctld, slurmd, slurm-client: the single-node Slurm of the sweep's cluster test
#   (scripts/slurm-local.sh; SKIP_SLURM=1 skips them and that test).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)

build_only=0
case "${1:-}" in
  build) build_only=1 ;;
  "") ;;
  *) echo "usage: ensure-deps.sh [build]" >&2; exit 2 ;;
esac

need_apt=()
pkgs=(liblapack-dev libblas-dev)
if [ "$build_only" = "0" ]; then
  pkgs+=(calculix-ccx python3-venv)
  [ "${SKIP_SLURM:-0}" = "1" ] || pkgs+=(munge slurmctld slurmd slurm-client)
fi
for pkg in "${pkgs[@]}"; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_apt+=("$pkg")
done
# python3-venv is only needed when the interpreter cannot make a venv by itself.
if [ ${#need_apt[@]} -gt 0 ] && python3 -m venv --help >/dev/null 2>&1; then
  need_apt=("${need_apt[@]/python3-venv}")
fi
need_apt=($(printf '%s\n' "${need_apt[@]}" | grep -v '^$' || true))
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "== installing Debian packages: ${need_apt[*]}"
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  # The daemons' packages must not start services (scripts/slurm-local.sh starts its own, with
  # its own configuration): without a policy-rc.d, one that denies starts is in place meanwhile.
  policy=/usr/sbin/policy-rc.d
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\nexit 101\n' | $sudo_cmd tee "$policy" >/dev/null
    $sudo_cmd chmod 755 "$policy"
    trap '$sudo_cmd rm -f "$policy"' EXIT
  fi
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

if [ "$build_only" = "0" ] && [ "${SKIP_PYTHON:-0}" != "1" ]; then
  if [ ! -x "$root/.venv/bin/python" ] || ! "$root/.venv/bin/python" -c "import fmpy, pythonfmu, control" 2>/dev/null; then
    echo "== creating Python venv .venv with fmpy, pythonfmu and python-control"
    [ -x "$root/.venv/bin/python" ] || python3 -m venv "$root/.venv"
    # pythonfmu pinned: the corpus tests expect 0.7's FMUs (their InitialUnknowns gap, their binary).
    "$root/.venv/bin/pip" install -q --disable-pip-version-check fmpy pythonfmu==0.7.0 control
  fi
fi
