"""Fault campaign: which single-part faults of the signal path does verify catch?

    .venv/bin/python scripts/fault_campaign.py --alpha 7700 --fc 10 [--json out.json]
        [--only REF[,REF...]] [--kinds x10,div10,open,short,swap]

Builds the design once, then for every single-part fault copies the build
folder, reads channel.cir back into a Circuit, mutates the Circuit, writes
channel.cir again with ``subckt_text`` and runs ``verify`` on the copy.

Faults (issue #8):

- every R and C of the signal-path stages (force_buffer, bridge, bridge_amp,
  scaling, filter, summing, integrator): value ×10, ÷10, open (R → 1e12 Ω,
  C → 1e-18 F), shorted (an extra 1 mΩ resistor ``RSHORTn`` across it);
- the two inputs of every amplifier (an op-amp or in-amp of the part
  library; the REF5050 reference is not one) swapped;
- controls that must pass: the unchanged folder and a decoupling capacitor ×10.

exc.cref and exc.cnr (the reference's output and noise-reduction
capacitors, stage ``bridge``) are decoupling-like parts: the excitation is
ratiometric, so the reference's noise and its capacitors do not reach the
signal at rest; their faults are run and listed separately (×10 and ÷10 of
the NR capacitor move no figure by more than 0.0002 %, measured 2026-12-15).

Prints one row per fault (fault, PASS/FAIL of verify, the failing check ids),
then the summary: caught / total, the escapes (faults verify passed) each with
the checks whose values moved most against the unchanged board (how much the
fault changes what the board does), the faults where verify raised, and
faults caught only by the netlist checks (the values read back) and not by
any simulated figure.
"""

import argparse
import json
import sys
import tempfile
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from circuitgen.build import build                     # noqa: E402
from circuitgen.model.design import Design                    # noqa: E402
from circuitgen.verify.faults import KINDS, faults as signal_faults, write_mutant  # noqa: E402
from circuitgen.io.readback import ReadbackError, read_build  # noqa: E402
from circuitgen.verify import verify                    # noqa: E402

#: Parts in the signal stages that are decoupling-like (reported apart).
DECOUPLING_LIKE = ("exc.cref", "exc.cnr")


def faults(circuit, kinds=KINDS):
    """[(name, category, function(circuit) -> mutated circuit)] for every fault."""
    return [(name, "decoupling-like" if c.role in DECOUPLING_LIKE else "signal", fn)
            for name, c, fn in signal_faults(circuit, kinds)]


def controls(circuit):
    """Mutants that must pass: the unchanged board, a decoupling capacitor ×10."""
    dec = next(c for c in circuit.components if c.role.startswith("dec.") and c.kind == "C")
    return [("unchanged", "control", None),
            (f"{dec.ref} {dec.role} x10", "control",
             lambda k, r=dec.ref: k.with_values({r: k[r].value * 10}))]


def run_mutant(built, name, mutate, workdir):
    """Copy ``built``, apply ``mutate`` to its read-back circuit, verify the copy."""
    return verify(write_mutant(built, Path(workdir) / "m", name, mutate))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=float, default=7700.0)
    ap.add_argument("--fc", type=float, default=10.0)
    ap.add_argument("--only", help="comma-separated references (R14,U9): only their faults")
    ap.add_argument("--kinds", default=",".join(KINDS), help=f"subset of {','.join(KINDS)}")
    ap.add_argument("--json", help="write every row to this JSON file")
    ap.add_argument("--no-controls", action="store_true")
    args = ap.parse_args()
    kinds = set(args.kinds.split(","))
    rows = []
    with tempfile.TemporaryDirectory(prefix="faults-") as tmp:
        built = Path(tmp) / "build"
        build(Design(alpha=args.alpha, fc_hz=args.fc), built)
        ckt = read_build(built).circuit
        todo = ([] if args.no_controls else controls(ckt)) + faults(ckt, kinds)
        if args.only:
            refs = set(args.only.upper().split(","))
            # the controls stay: the unchanged board is what escapes are measured against
            todo = [t for t in todo if t[1] == "control" or t[0].split()[0] in refs]
        print(f"# α={args.alpha:g} fc={args.fc:g}: {len(todo)} mutants", flush=True)
        print(f"{'fault':<34} {'category':<15} {'verify':<6} {'s':>5}  failing checks",
              flush=True)
        for name, cat, mutate in todo:
            t = time.perf_counter()
            row = {"fault": name, "category": cat, "passed": None, "failed": [], "error": None}
            try:
                res = run_mutant(built, name, mutate, tmp)
                row["passed"] = res.passed
                row["failed"] = [c.id for c in res.failed]
                row["values"] = {c.id: c.value for c in res.checks
                                 if not c.id.startswith("netlist.diff.")}
            except ReadbackError as exc:
                row["error"] = f"ReadbackError: {exc}"
            except Exception as exc:          # report every crash, with its traceback
                row["error"] = f"{type(exc).__name__}: {exc}"
                row["traceback"] = traceback.format_exc()
            row["seconds"] = time.perf_counter() - t
            rows.append(row)
            status = "ERROR" if row["error"] else ("PASS" if row["passed"] else "FAIL")
            detail = row["error"] or " ".join(row["failed"])
            print(f"{name:<34} {cat:<15} {status:<6} {row['seconds']:>5.1f}  {detail}",
                  flush=True)
    summary(rows)
    if args.json:
        Path(args.json).write_text(json.dumps({"alpha": args.alpha, "fc": args.fc, "rows": rows},
                                              indent=1) + "\n")


def moved(row, base, n=3):
    """The ``n`` checks whose values moved most from ``base`` (relative)."""
    out = []
    for k, v in row.get("values", {}).items():
        b = base.get(k)
        if b is None or not all(isinstance(x, (int, float)) for x in (v, b)):
            continue
        if b != b or v != v or b == 0:    # NaN, or no relative change from 0
            continue
        rel = abs(v - b) / max(abs(b), 1e-30) if v != b else 0.0
        out.append((rel, k))
    return sorted(out, reverse=True)[:n]


def summary(rows):
    print()
    base = next((r.get("values", {}) for r in rows if r["fault"] == "unchanged"), {})
    for cat in ("signal", "decoupling-like"):
        rs = [r for r in rows if r["category"] == cat]
        if not rs:
            continue
        caught = [r for r in rs if r["passed"] is False]
        esc = [r for r in rs if r["passed"] is True]
        err = [r for r in rs if r["error"]]
        print(f"{cat} faults caught: {len(caught)} / {len(rs)} (escapes {len(esc)}, "
              f"verify raised {len(err)})")
        for r in esc:
            most = ", ".join(f"{k} {rel * 100:.3g} %" for rel, k in moved(r, base)) if base \
                else "(no unchanged control run)"
            print(f"  ESCAPE  {r['fault']}: moved most {most}")
    ctl = [r for r in rows if r["category"] == "control"]
    for r in ctl:
        ok = r["passed"] is True
        print(f"control {r['fault']}: {'passes (as it must)' if ok else 'DOES NOT PASS'}"
              + ("" if ok else f" {r['error'] or ' '.join(r['failed'])}"))
    errs = [r for r in rows if r["error"]]
    print(f"verify raised: {len(errs)}")
    for r in errs:
        print(f"  {r['fault']}: {r['error']}")
        if r.get("traceback"):
            print("    " + r["traceback"].rstrip().replace("\n", "\n    "))
    only_net = [r for r in rows if r["passed"] is False and r["category"] != "control"
                and all(i.startswith("netlist.") for i in r["failed"])]
    print(f"caught only by the netlist checks (values read back), no simulated figure: "
          f"{len(only_net)}")
    for r in only_net:
        print(f"  {r['fault']}: {' '.join(r['failed'])}")


if __name__ == "__main__":
    main()
