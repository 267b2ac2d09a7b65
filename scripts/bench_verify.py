"""Benchmark: how long build, verify and report take, and what share is ngspice.

    .venv/bin/python scripts/bench_verify.py [--repeat N]

Prints figures; asserts nothing (speed is shown, not tested).
"""

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from circuitgen.build import build          # noqa: E402
from circuitgen.design import Design        # noqa: E402
from circuitgen.report import report        # noqa: E402
from circuitgen.verify import verify        # noqa: E402

DESIGNS = [(7700.0, 10.0), (3000.0, 2.0), (12000.0, 30.0)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per design (default 3)")
    args = ap.parse_args()
    print(f"{'design':<16} {'build s':>8} {'verify s':>9} {'ngspice s':>10} {'ngspice %':>10} "
          f"{'runs':>5} {'report s':>9}")
    for alpha, fc in DESIGNS:
        b, v, n, rep, runs = [], [], [], [], 0
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "b"
                t = time.perf_counter()
                build(Design(alpha=alpha, fc_hz=fc), out)
                b.append(time.perf_counter() - t)
                res = verify(out)
                v.append(res.timing["total_s"])
                n.append(res.timing["ngspice_s"])
                runs = res.timing["runs"]
                t = time.perf_counter()
                report(out)
                rep.append(time.perf_counter() - t)
        mb, mv, mn, mr = (statistics.median(x) for x in (b, v, n, rep))
        print(f"α={alpha:g} fc={fc:g}".ljust(16) + f" {mb:>8.3f} {mv:>9.3f} {mn:>10.3f} "
              f"{100 * mn / (mb + mv):>9.1f}% {runs:>5} {mr:>9.3f}")
    print("median of", args.repeat, "runs each; build includes the schematic SVGs; "
          "ngspice % = time inside ngspice / (build + verify)")


if __name__ == "__main__":
    main()
