#!/usr/bin/env bash
# KiCad 6 and its headless checks, for circuitgen's KiCad project (docs/kicad.md):
#   the Debian packages kicad kicad-symbols kicad-footprints (KiCad 6.0.11 on
#   Debian 12: eeschema, the standard symbol and footprint libraries under
#   /usr/share/kicad), xvfb and xdotool (eeschema runs on a virtual display);
#   KiAuto (PyPI kiauto: eeschema_do run_erc / netlist / export) in
#   .venv-kicad, a virtual environment made from Debian's /usr/bin/python3 with
#   --system-site-packages, because KiAuto imports KiCad's pcbnew module, which
#   is built for that Python.
# Run by `./setup.sh --kicad` and by .ci/run; about a minute on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
need=()
command -v eeschema >/dev/null 2>&1 || need+=(kicad)
[ -d /usr/share/kicad/symbols ] || need+=(kicad-symbols)
[ -d /usr/share/kicad/footprints ] || need+=(kicad-footprints)
command -v Xvfb >/dev/null 2>&1 || need+=(xvfb)
command -v xdotool >/dev/null 2>&1 || need+=(xdotool)
/usr/bin/python3 -m venv --help >/dev/null 2>&1 || need+=(python3-venv)
/usr/bin/python3 -m pip --version >/dev/null 2>&1 || need+=(python3-pip)
if [ "${#need[@]}" -gt 0 ]; then
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "install_kicad: no apt-get here; install KiCad 6 (${need[*]}) with your package" \
         "manager" >&2
    exit 1
  fi
  echo "install_kicad: installing ${need[*]} (Debian packages)"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi
/usr/bin/python3 -c "import pcbnew" \
  || { echo "install_kicad: /usr/bin/python3 cannot import KiCad's pcbnew" >&2; exit 1; }
if [ ! -x .venv-kicad/bin/eeschema_do ]; then
  echo "install_kicad: KiAuto into .venv-kicad (from /usr/bin/python3, system site packages)"
  /usr/bin/python3 -m venv --system-site-packages .venv-kicad
  .venv-kicad/bin/python -m pip install -q --disable-pip-version-check 'kiauto>=2.3'
fi
echo "install_kicad: KiCad $(dpkg-query -W -f='${Version}' kicad 2>/dev/null || echo '(version unknown)'), \
$(.venv-kicad/bin/eeschema_do --version 2>&1 | head -n 1 | cut -d' ' -f1-2)"
