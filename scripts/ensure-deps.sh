#!/usr/bin/env bash
# Installs what the project needs on a fresh Debian machine (idempotent, quiet when all is there):
# - liblapack-dev, libblas-dev: clarabel's PSD cone (actuator/sensor placement bound);
# - calculix-ccx: the external solid reference (scripts/solid-reference, its self-check in scripts/test.sh);
# - a Python venv at .venv with fmpy: the external checks of exported FMUs.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)

need_apt=()
for pkg in liblapack-dev libblas-dev calculix-ccx python3-venv; do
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
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

if [ "${SKIP_PYTHON:-0}" != "1" ]; then
  if [ ! -x "$root/.venv/bin/python" ] || ! "$root/.venv/bin/python" -c "import fmpy" 2>/dev/null; then
    echo "== creating Python venv .venv with fmpy"
    python3 -m venv "$root/.venv"
    "$root/.venv/bin/pip" install -q --disable-pip-version-check fmpy
  fi
fi
