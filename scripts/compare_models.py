"""The figures that move when vendor models replace the built-in ones (issue 21, item 5).

    .venv/bin/python scripts/compare_models.py DESIGN.toml [--out DIR] [--all]
        [--skip protection_step] [--json out.json]

Builds the design file twice into DIR (default: a temporary folder): as
written, with its ``[models]`` (vendor models), and with the ``[models]``
table left out (circuitgen's built-in macro-models); simulates both with the
same decks (all but ``--skip``: by default the ±40 V protection step, which
may not converge with vendor models, see docs/models.md) and runs verify's
checks on each. Prints a table: check, built-in, vendor, difference, and each
one's status; by default only the rows that differ by more than 0.1 % (or
change status), ``--all`` every row.
"""

import argparse
import json
import math
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from circuitgen.build import build                              # noqa: E402
from circuitgen.io.design_file import load_design               # noqa: E402
from circuitgen.io.readback import read_build                   # noqa: E402
from circuitgen.sim.simulate import simulate                    # noqa: E402
from circuitgen.sim.verification_decks import build_decks       # noqa: E402
from circuitgen.verify import check_results                     # noqa: E402


def _run(folder: Path, skip: set[str]) -> dict[str, tuple[float, str, str]]:
    b = read_build(folder)
    names = {dk.name for dk in build_decks(b)[0]} - skip
    sim = simulate(b, only=names, progress=lambda m: print(f"  {folder.name}: {m}",
                                                           file=sys.stderr))
    res = check_results(b, sim)
    return {c.id: (c.value, c.status, c.name) for c in res.checks}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("design", help="a design file with a [models] table")
    ap.add_argument("--out", default=None, help="folder for the two builds (default: temporary)")
    ap.add_argument("--skip", default="protection_step",
                    help="decks to leave out, comma-separated (default: protection_step)")
    ap.add_argument("--all", action="store_true", help="print every check, not only those that move")
    ap.add_argument("--json", default=None, help="also write the table as JSON here")
    args = ap.parse_args()
    vendor_design = load_design(args.design)
    if not vendor_design.models:
        print(f"{args.design}: no [models] table: nothing to compare", file=sys.stderr)
        return 2
    tmp = tempfile.TemporaryDirectory(prefix="circuitgen-compare-")
    root = Path(args.out or tmp.name)
    builds = {"built-in": replace(vendor_design, models=()), "vendor": vendor_design}
    for name, d in builds.items():
        build(d, root / name, schematics=False)
    skip = {s for s in args.skip.split(",") if s}
    got = {name: _run(root / name, skip) for name in builds}
    rows = []
    for cid, (v0, s0, label) in got["built-in"].items():
        v1, s1, _ = got["vendor"].get(cid, (math.nan, "absent", label))
        diff = (v1 / v0 - 1) * 100 if v0 not in (0.0,) and math.isfinite(v0) else math.nan
        moved = s0 != s1 or not math.isfinite(diff) or abs(diff) > 0.1
        if args.all or moved:
            rows.append({"check": cid, "what": label, "built_in": v0, "vendor": v1,
                         "difference": v1 - v0, "difference_pct": diff, "status_built_in": s0, "status_vendor": s1})
    w = max([len(r["check"]) for r in rows] + [5])
    print(f"{'check':<{w}} {'built-in':>12} {'vendor':>12} {'difference':>12} {'diff %':>9}  "
          "status")
    for r in rows:
        print(f"{r['check']:<{w}} {r['built_in']:>12.5g} {r['vendor']:>12.5g} "
              f"{r['difference']:>12.4g} {r['difference_pct']:>9.3g}  {r['status_built_in']} -> {r['status_vendor']}")
    print(f"{len(rows)} of {len(got['built-in'])} checks move by more than 0.1 % or change "
          f"status (decks left out: {', '.join(sorted(skip)) or 'none'})")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
