"""Bill of materials and the component records of design.json."""

import csv
import dataclasses
import io

from circuitgen.model.catalog import CatalogError, bom_fields, family_of
from circuitgen.model.parts import PARTS
from circuitgen.core.units import eng, short

__all__ = ["component_records", "bom_csv", "CHANNELS", "ORDER_COLUMNS"]

CHANNELS = 2
_UNIT = {"R": "Ω", "C": "F"}
#: The orderable columns (circuitgen.catalog), after the descriptive ones.
ORDER_COLUMNS = ("manufacturer", "mpn", "package", "tcr_ppm_per_k", "power_w", "voltage_v",
                 "dielectric")


def _description(c):
    if c.kind == "U":
        p = PARTS[c.part]
        return f"{p.maker} {p.name}: {p.kind}"
    if c.series == "bridge completion":
        return ("resistor, bulk metal foil, bridge completion (strain-gauge dummy): Vishay Foil "
                "Resistors Z201 (Z-foil); both on one copper island beside the bridge connector")
    if c.series == "trimmer":
        return ("trimmer, 25-turn cermet, bridge zero (Bourns 3296W-1-103LF); wiper "
                "to the balance resistor")
    if c.role == "trim.rbal":
        return "resistor, bulk metal foil, bridge balance (Vishay Foil Resistors Z201, Z-foil)"
    if c.role == "force.rbias":
        return "resistor, high-value thick film (≥ 100 MΩ class)"
    try:
        fam = family_of(c)
    except CatalogError:
        return {"R": "resistor", "C": "capacitor"}[c.kind]
    if c.kind == "R":
        return "resistor, thick film" if fam.key == "crcw_low" else "resistor, thin film"
    if c.stage == "supply":
        what = "bulk decoupling at the board entry" if c.role.startswith("bulk.") else "decoupling"
        return f"capacitor, {fam.dielectric} ceramic, {what}"
    if c.role == "exc.cref":
        return f"capacitor, {fam.dielectric} ceramic, reference output (REF50xx: 1–50 µF)"
    if c.role == "exc.cnr":
        return f"capacitor, {fam.dielectric} ceramic, reference noise reduction (TRIM/NR)"
    return f"capacitor, {fam.dielectric}"


def component_records(circuit):
    """One record per component of the channel, in signal order."""
    out = []
    for c in circuit.components:
        rec = {"ref": c.ref, "kind": c.kind, "stage": c.stage, "role": c.role,
               "nodes": list(c.nodes), "description": _description(c)}
        if c.kind == "U":
            rec.update(part=c.part, value=c.part, label=c.label)
        else:
            rec.update(value=short(c.value), value_si=c.value, unit=_UNIT[c.kind],
                       display=eng(c.value, _UNIT[c.kind]), series=c.series,
                       tolerance=c.tolerance, label=c.label)
        out.append(rec)
    return out


def bom_csv(circuit):
    """The BOM of the two-channel board: one line per distinct part and value.
    The bridge trimmer, two components in the circuit (trim.upper, trim.lower:
    its setting), is one line: the trimmer of their sum, ±10 %."""
    groups = {}
    items = []
    for c in circuit.components:
        if c.role == "trim.lower":
            continue
        if c.role == "trim.upper":
            lower = circuit.by_role("trim.lower")
            c = dataclasses.replace(c, ref=f"{c.ref}/{lower.ref}", value=c.value + lower.value,
                                    tolerance=0.1)
        items.append(c)
    for c in items:
        key = (c.kind, c.part or "", c.value or 0.0, c.series or "", c.tolerance or 0.0,
               _description(c))
        groups.setdefault(key, []).append(c)
    kind_order = {"U": 0, "R": 1, "C": 2}
    rows = sorted(groups.items(), key=lambda kv: (kind_order[kv[0][0]], kv[0][1], kv[0][2]))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["references (per channel)", "quantity per channel", "quantity (board, 2 channels)",
                "value", "part", "series", "tolerance", "description", "stages",
                *ORDER_COLUMNS])
    for (kind, partname, value, series, tol, desc), comps in rows:
        val = partname if kind == "U" else eng(value, _UNIT[kind])
        tol_txt = "" if kind == "U" else f"±{tol * 100:g} %"
        stages = sorted({c.stage for c in comps})
        try:
            order = bom_fields(comps[0])
        except CatalogError as exc:               # loud in the file, in verify, in the tests
            order = {k: "n/a" for k in ORDER_COLUMNS}
            order.update(manufacturer="MISSING", mpn=f"MISSING: {exc}", package="MISSING")
        w.writerow([" ".join(c.ref for c in comps), len(comps), CHANNELS * len(comps), val,
                    partname, series, tol_txt, desc, " ".join(stages),
                    *(order[k] for k in ORDER_COLUMNS)])
    return buf.getvalue()
