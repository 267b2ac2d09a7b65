"""The design grid of issue 9: does every build pass verify with orderable parts?

    .venv/bin/python scripts/grid_verify.py [--alpha 50,1000,7700,30000]
        [--fc 0.6,1,3,10,100] [--json out.json]

For every α × f_c it builds the design into a temporary folder, runs
``verify`` on it and reads what was written:

- verify: PASS, or the ids of the failing checks;
- the largest capacitor in the filter and integrator stages (limit 1 µF);
- the smallest resistor of the channel (limit 10 Ω), but the bridge inputs'
  1 Ω protection resistors (R_SG_SERIES: a noise budget sets them, not a gain);
- the BOM: every line has manufacturer, mpn and package, resistor lines a TCR
  and a power rating, capacitor lines a voltage rating and a dielectric.

Prints one row per design, then the summary; exit status 1 when any design
misses any of them. About 3 s a design on a 2-core machine.
"""

import argparse
import csv
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from circuitgen.build import build                     # noqa: E402
from circuitgen.model.design import Design                    # noqa: E402
from circuitgen.core.errors import CircuitgenError           # noqa: E402
from circuitgen.verify import verify                    # noqa: E402

C_MAX_F = 1e-6
R_MIN_OHM = 10.0
#: BOM columns every line fills, and those of resistor / capacitor lines.
BOM_ALL = ("manufacturer", "mpn", "package")
BOM_R = ("tcr_ppm_per_k", "power_w")
BOM_C = ("voltage_v", "dielectric")


def bom_gaps(path):
    """['ref: column', ...] for every empty cell the BOM must fill."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    gaps = []
    for row in rows:
        refs = row.get("references (per channel)", "?")
        kind = refs.split()[0][0] if refs.strip() else "?"
        need = BOM_ALL + (BOM_R if kind == "R" else BOM_C if kind == "C" else ())
        gaps += [f"{refs.split()[0]}: {col}" for col in need if not (row.get(col) or "").strip()]
    return gaps


def check_design(alpha, fc, tmp):
    out = Path(tmp) / f"a{alpha:g}-f{fc:g}"
    syn = build(Design(alpha=alpha, fc_hz=fc), out).syn
    res = verify(out)
    ckt = syn.circuit
    caps = [c.value for c in ckt.components
            if c.kind == "C" and c.stage in ("filter", "integrator")]
    res_min = min(c.value for c in ckt.components
                  if c.kind == "R" and not c.role.startswith("ina.rs_"))
    return {"alpha": alpha, "fc": fc, "passed": res.passed,
            "failed": [c.id for c in res.failed], "c_max_f": max(caps),
            "r_min_ohm": res_min, "bom_gaps": bom_gaps(out / "bom.csv")}


def _floats(text):
    return [float(x) for x in text.split(",")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=_floats, default=[50.0, 1000.0, 7700.0, 30000.0],
                    help="integrator gains, 1/s, comma-separated (default the issue's four)")
    ap.add_argument("--fc", type=_floats, default=[0.6, 1.0, 3.0, 10.0, 100.0],
                    help="crossover frequencies, Hz, comma-separated (default the issue's five)")
    ap.add_argument("--json", help="write every row to this JSON file")
    args = ap.parse_args()
    rows = []
    print(f"{'α 1/s':>7} {'f_c Hz':>7} {'verify':<6} {'C max':>8} {'R min':>8} {'BOM':>5} "
          f"{'s':>5}  failing", flush=True)
    with tempfile.TemporaryDirectory(prefix="grid-") as tmp:
        for alpha in args.alpha:
            for fc in args.fc:
                t = time.perf_counter()
                try:
                    row = check_design(alpha, fc, tmp)
                except CircuitgenError as exc:
                    row = {"alpha": alpha, "fc": fc, "passed": False, "error": str(exc),
                           "failed": [], "c_max_f": float("nan"), "r_min_ohm": float("nan"),
                           "bom_gaps": []}
                row["ok"] = (row["passed"] and row["c_max_f"] <= C_MAX_F * (1 + 1e-9)
                             and row["r_min_ohm"] >= R_MIN_OHM and not row["bom_gaps"])
                row["seconds"] = time.perf_counter() - t
                rows.append(row)
                detail = row.get("error") or " ".join(row["failed"] + row["bom_gaps"][:3])
                print(f"{alpha:>7g} {fc:>7g} {'PASS' if row['passed'] else 'FAIL':<6} "
                      f"{row['c_max_f'] * 1e9:>6.4g}nF {row['r_min_ohm']:>7.4g}Ω "
                      f"{len(row['bom_gaps']):>5} {row['seconds']:>5.1f}  {detail}", flush=True)
    bad = [r for r in rows if not r["ok"]]
    print(f"\n{len(rows) - len(bad)} / {len(rows)} designs pass verify with C ≤ 1 µF in the "
          f"filter and integrator, R ≥ 10 Ω and a full BOM")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
