#!/usr/bin/env bash
# circuitgen: install everything and build the reference design.
#   ngspice 39 and libngspice0 from the system packages (when missing),
#   a virtual environment .venv with circuitgen and its test tools,
#   then: circuitgen build --alpha 7700 --fc 10   (output in build/)
# ./setup.sh --kicad also installs KiCad 6 and KiAuto (scripts/install_kicad.sh),
# which the tests marked `kicad` need (docs/kicad.md); without it they skip.
set -euo pipefail
cd "$(dirname "$0")"
WITH_KICAD=0
for arg in "$@"; do
  case "$arg" in
    --kicad) WITH_KICAD=1 ;;
    *) echo "setup: unknown option $arg (accepted: --kicad)" >&2; exit 2 ;;
  esac
done

have_ngspice() {
  command -v ngspice >/dev/null 2>&1 || return 1
  [ -n "${NGSPICE_LIBRARY_PATH:-}" ] && [ -e "$NGSPICE_LIBRARY_PATH" ] && return 0
  local lib
  for lib in /usr/lib/*/libngspice.so.0 /usr/lib/libngspice.so.0 /usr/lib64/libngspice.so.0 \
             /usr/local/lib/libngspice.so.0 /usr/local/lib/libngspice.so; do
    [ -e "$lib" ] && return 0
  done
  return 1
}

if ! have_ngspice; then
  echo "setup: installing ngspice and libngspice0 (Debian packages)"
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq ngspice libngspice0 >/dev/null
  else
    echo "setup: no apt-get here; install ngspice and its shared library (libngspice) with" \
         "your package manager, then run this again" >&2
    exit 1
  fi
fi

PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $("$PY" --version)"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]'
if [ "$WITH_KICAD" -eq 1 ]; then
  bash scripts/install_kicad.sh
elif ! command -v eeschema >/dev/null 2>&1; then
  echo "setup: KiCad not installed: the KiCad tests will skip (./setup.sh --kicad installs it)"
fi
echo "setup: running circuitgen build --alpha 7700 --fc 10"
.venv/bin/circuitgen build --alpha 7700 --fc 10
