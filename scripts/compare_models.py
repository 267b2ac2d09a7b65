"""The figures that move when vendor models replace the built-in ones (issue 21, item 5).

    .venv/bin/python scripts/compare_models.py DESIGN.toml [--out DIR] [--all]
        [--skip protection_step] [--json out.json]

Builds the design file into DIR (default: a temporary folder) with its
``[models]`` (vendor models), simulates it and the same board with the
built-in macro-models (``circuitgen.verify.compare.builtin_board``) with the
same decks (all but ``--skip``; none by default) and runs verify's checks on
each. Prints a table: check, built-in, vendor, difference, and each one's
status; by default only the rows that differ by more than 0.1 % (or change
status), ``--all`` every row. ``circuitgen verify DIR --compare-models`` does
the same on a build folder, every deck; this script is for a design file
and a subset of the decks.
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from circuitgen.build import build                              # noqa: E402
from circuitgen.io.design_file import load_design               # noqa: E402
from circuitgen.io.readback import read_build                   # noqa: E402
from circuitgen.sim.simulate import simulate                    # noqa: E402
from circuitgen.sim.verification_decks import build_decks       # noqa: E402
from circuitgen.verify import check_results                     # noqa: E402
from circuitgen.verify.compare import builtin_board, compare_rows, compare_table  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("design", help="a design file with a [models] table")
    ap.add_argument("--out", default=None, help="folder for the two builds (default: temporary)")
    ap.add_argument("--skip", default="",
                    help="decks to leave out by name or bench (protection_step: both of its "
                         "decks), comma-separated (default: none)")
    ap.add_argument("--all", action="store_true", help="print every check, not only those that move")
    ap.add_argument("--json", default=None, help="also write the table as JSON here")
    args = ap.parse_args()
    vendor_design = load_design(args.design)
    if not vendor_design.models:
        print(f"{args.design}: no [models] table: nothing to compare", file=sys.stderr)
        return 2
    tmp = tempfile.TemporaryDirectory(prefix="circuitgen-compare-")
    root = Path(args.out or tmp.name)
    build(vendor_design, root / "vendor", schematics=False)
    vendor = read_build(root / "vendor")
    skip = {s for s in args.skip.split(",") if s}
    # a deck is left out by its name or its bench's (protection_step: both channels)
    names = {dk.name for dk in build_decks(vendor)[0] if dk.name not in skip
             and dk.bench not in skip}
    got = {}
    for name, b in (("vendor", vendor), ("built-in", builtin_board(vendor, root / "built-in"))):
        sim = simulate(b, only=names, progress=lambda m, n=name: print(f"  {n}: {m}",
                                                                       file=sys.stderr))
        got[name] = check_results(b, sim)
    rows = compare_rows(got["built-in"], got["vendor"])
    print(compare_table(rows, every=args.all))
    print(f"decks left out: {', '.join(sorted(skip)) or 'none'}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
