"""Checks on the circuit read back from channel.cir: what its values
realize against the request, and what differs from what build wrote."""

from __future__ import annotations

import math

from circuitgen.analysis.dissipation import resistor_dissipation_w
from circuitgen.analysis.noise_budget import NOISE_SHARE_MAX, SHARE_BAND_HZ, resistor_noise_shares
from circuitgen.analysis.tolerance import corner_worst, path_mismatch, path_refs
from circuitgen.core.errors import CatalogError
from circuitgen.io.readback import BuiltBoard, design_circuit
from circuitgen.model.circuit import Circuit
from circuitgen.model.catalog import FILM_MAX_F, RAIL_SPAN_MARGIN, bom_fields, family_of
from circuitgen.model.figures import figure
from circuitgen.model.parts import PARTS, Reference
from circuitgen.model.roles import difference_gains, ref_common_mode
from circuitgen.verify.checks import VerifyResult, realization_limit_pct

__all__ = ["netlist_checks", "realization_checks"]

#: the ground difference between the REF source and the board that the
#: differential reference input must reject, and the position it may move
#: (issue 19, item 5: 100 mV → at most 0.3 nm)
REF_COMMON_MODE_V = 0.1
REF_COMMON_MODE_MAX_M = 0.3e-9

#: the realized figures checked against the request (netlist.<key>_error_pct)
_REALIZED = ("alpha", "fc", "g_h", "g_l", "bridge_gain", "f_hp")


def _balance(ckt: Circuit) -> float:
    """The difference amplifier's REF gain over its POS gain, − 1."""
    k_ref, k_pos = difference_gains(ckt)
    return k_ref / k_pos - 1


def realization_checks(board: BuiltBoard, res: VerifyResult) -> None:
    """netlist.<key>_error_pct: what the values realize against the request."""
    d, r = board.design, board.realized
    lim = realization_limit_pct(d)
    for key in _REALIZED:
        v = r[key]
        cid = f"netlist.{key}_error_pct"
        unit = figure(cid).compared_unit
        res.add(cid, abs(v["error_pct"]), lim, reference=v["requested"],
                why=f"from the values in channel.cir: {v['realized']:.6g} {unit} for "
                    f"{v['requested']:.6g} {unit}; E-series realization ≤ {lim:g} %")


def netlist_checks(board: BuiltBoard, res: VerifyResult) -> None:
    d, r = board.design, board.realized
    realization_checks(board, res)
    gen = design_circuit(board.record["components"])
    bal_lim = 100 * corner_worst(_balance, gen, [gen.by_role(f"err.r{i}").ref for i in (1, 2, 3, 4)])
    res.add("netlist.diff_balance_pct", abs(r["diff_balance"]["error_pct"]), bal_lim + 1e-9,
            why=f"the four matched resistors at their ±{(gen.by_role('err.r1').tolerance or 0) * 100:g} % "
                f"corners give up to {bal_lim:.3g} %; beyond it the loop holds POS at a scaled REF")
    # the differential reference input: a ground difference common to REF and
    # REFN, through the read-back values at their tolerance corners
    ckt = board.circuit
    err_refs = [ckt.by_role(f"err.r{i}").ref for i in (1, 2, 3, 4)]
    cm = corner_worst(ref_common_mode, ckt, err_refs) * REF_COMMON_MODE_V \
        * d.plant.dc_gain_m_per_v
    t_max = REF_COMMON_MODE_MAX_M / (2 * REF_COMMON_MODE_V * d.plant.dc_gain_m_per_v)
    res.add("netlist.ref_common_mode_m", cm, REF_COMMON_MODE_MAX_M, cm_mv=1e3 * REF_COMMON_MODE_V,
            why=f"POS = (k_ref − k_refn)/k_pos·V_cm, ≈ 2t·V_cm at tolerance t, times "
                f"{d.plant.dc_gain_m_per_v * 1e6:.3g} µm/V: matched to ±{t_max * 100:.2g} % or "
                "better (docs/stages.md, grounding)")
    # the reference's output capacitor: its range is a datasheet rule for
    # stability, which the macro-model (an ideal regulator) cannot show
    ref_u = board.circuit.by_role("exc.ref")
    part = PARTS[str(ref_u.part)]
    assert isinstance(part, Reference)
    caps = [c for c in board.circuit.components if c.kind == "C" and c.value is not None
            and set(n.lower() for n in c.nodes) == {ref_u.nodes[1].lower(), "0"}]
    c_out = sum(c.ohms_or_farads for c in caps)
    names = ", ".join(c.ref for c in caps) or "none"
    why = (f"{part.name} is stable with {part.cout_min_f * 1e6:g}–{part.cout_max_f * 1e6:g} µF "
           f"at its output ({part.datasheet}); a datasheet rule, which its macro-model (an "
           "ideal regulator) cannot show")
    res.add("netlist.reference_cap_min_f", c_out, part.cout_min_f, why=why, part=part.name,
            refs=names)
    res.add("netlist.reference_cap_max_f", c_out, part.cout_max_f, why=why, part=part.name,
            refs=names)
    _order_checks(board, res)
    refs = path_refs(gen)
    mm_lim = 100 * corner_worst(lambda c: path_mismatch(d, c), gen, refs)
    res.figures["path_mismatch_limit_pct"] = mm_lim
    res.figures["realized"] = {k: v["realized"] for k, v in r.items()}
    for diff in board.differences:
        res.add(f"netlist.diff.{diff.ref}.{diff.what}", float("nan"), float("nan"),
                why=diff.text, ref=diff.ref, what=diff.what)


def _order_checks(board: BuiltBoard, res: VerifyResult) -> None:
    """The orderable parts of the board read back (circuitgen.model.catalog): every
    component has a family; the resistors' worst-case dissipation is under
    half their rating; the capacitors' rated voltage covers the rails' span
    with margin; the filter and integrator capacitors are at most 1 µF and
    their resistors' noise stays under 1 % of their path's power."""
    ckt, d = board.circuit, board.design
    missing = []
    for c in ckt.components:
        try:
            bom_fields(c)
        except CatalogError as exc:
            missing.append(str(exc))
    res.add("netlist.orderable_missing", len(missing), 0, why="; ".join(missing) or
            "every component has a manufacturer family and part number (circuitgen.model.catalog)")
    rs = [c for c in ckt.components if c.kind == "R" and c.value]
    if rs and not missing:
        p = resistor_dissipation_w(ckt, d.board.supply_v)
        ratio = {c.ref: p[c.ref] / (family_of(c).power_w or math.nan) for c in rs}
        worst = max(ratio, key=lambda ref: ratio[ref])
        res.figures["resistor_dissipation_w"] = {k: float(f"{v:.4g}") for k, v in p.items()}
        res.add("netlist.resistor_power_ratio", ratio[worst], 0.5, ref=worst,
                why=f"{worst}: {p[worst] * 1e3:.3g} mW of {family_of(ckt[worst]).power_w:g} W, the "
                    "largest voltage its nets can take between them squared over R (catalog."
                    "resistor_dissipation_w); at most half the rating")
    cs = [c for c in ckt.components if c.kind == "C" and c.value]
    if cs and not missing:
        span = 2 * d.board.supply_v
        volts = {c.ref: family_of(c).voltage_v or math.nan for c in cs}
        low = min(volts, key=lambda ref: volts[ref])
        res.add("netlist.capacitor_voltage_margin", volts[low] / span, RAIL_SPAN_MARGIN, ref=low,
                why=f"{low} rated {volts[low]:g} V against ±{d.board.supply_v:g} V rails "
                    f"({span:g} V span), at least {RAIL_SPAN_MARGIN:g}×")
    sig = [c for c in cs if c.stage in ("filter", "integrator")]
    if sig:
        big = max(sig, key=lambda c: c.ohms_or_farads)
        res.add("netlist.signal_capacitor_max_f", big.ohms_or_farads, FILM_MAX_F, ref=big.ref,
                why="issue 9: at most 1 µF in the filter and integrator (C0G to 220 nF, film "
                    "above); the resistor is raised instead")
    try:
        shares = resistor_noise_shares(board)
    except KeyError:
        return
    for role, cid, what in (("filter.r", "filter_resistor", "the strain path's (bridge, in-amp, "
                                                              "g_L stage, itself) through F_L"),
                            ("int.r", "integrator_resistor", "the total at POS (its noise adds "
                                                              "to ERR like POS noise)")):
        res.add(f"netlist.{cid}_noise_share_pct", 100 * shares[role], 100 * NOISE_SHARE_MAX,
                ref=ckt.by_role(role).ref,
                why=f"analytic budget (budget.resistor_noise_shares): 4kTR against {what}, "
                    f"RMS over {SHARE_BAND_HZ[0]:g} Hz–{SHARE_BAND_HZ[1]:g} Hz; 1 % of the power "
                    "is 0.5 % of the RMS")
