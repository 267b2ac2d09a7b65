"""Benchmark: whole-process times of verify, of its decks in plain ngspice, and
of the main command.

    .venv/bin/python scripts/bench_verify.py [--repeat N]

For each design it builds a folder once (--no-verify), then times, as a user
would see them (whole processes, wall clock):

* ``circuitgen verify DIR --decks DECKS``;
* ``ngspice -b NAME.cir`` for every deck verify wrote, one after another;
* ``circuitgen build --alpha A --fc F`` with verify and report (a fresh
  folder each time).

The issue's targets (2-core machine): verify ≤ 1.5 × the decks in plain
ngspice; the reference build with verify and report ≤ 6 s. Prints figures;
asserts nothing (speed is shown, not tested). Run it on a quiet machine.
"""

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CG = str(Path(sys.executable).parent / "circuitgen")
DESIGNS = [(7700.0, 10.0), (3000.0, 2.0), (12000.0, 30.0)]


def _wall(cmd, cwd=None):
    t = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-400:]}")
    return dt


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each timing (default 3)")
    args = ap.parse_args()
    ngspice = shutil.which("ngspice")
    print(f"{'design':<16} {'verify s':>9} {'decks in ngspice -b s':>22} {'ratio':>6} "
          f"{'decks':>6} {'build+verify+report s':>22}")
    for alpha, fc in DESIGNS:
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            out, decks = tmp / "b", tmp / "decks"
            _wall([CG, "build", "--alpha", str(alpha), "--fc", str(fc), "--no-verify",
                   "--out", str(out)])
            v, n, b = [], [], []
            for i in range(args.repeat):
                shutil.rmtree(decks, ignore_errors=True)
                v.append(_wall([CG, "verify", str(out), "--decks", str(decks)]))
                files = sorted(decks.glob("*.cir"))
                n.append(sum(_wall([ngspice, "-b", p.name], cwd=decks) for p in files))
                b.append(_wall([CG, "build", "--alpha", str(alpha), "--fc", str(fc),
                                "--out", str(tmp / f"full{i}")]))
            mv, mn, mb = (statistics.median(x) for x in (v, n, b))
            print(f"α={alpha:g} fc={fc:g}".ljust(16) + f" {mv:>9.2f} {mn:>22.2f} "
                  f"{mv / mn:>6.2f} {len(files):>6} {mb:>22.2f}")
    print(f"median of {args.repeat}; whole processes, wall clock; verify runs its decks one at "
          "a time while it imports python-control and scipy on the other core; the decks "
          "column runs them one after another in ngspice -b")


if __name__ == "__main__":
    main()
