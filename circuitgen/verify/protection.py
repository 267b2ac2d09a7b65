"""Checks on the input protection of the high-impedance force-sensor input
(issue 9): a ±40 V step of the sensor's source behind its capacitance
(deck ``protection_step``), the clamp's worst-case leakage into the bias
resistor, its effect on f_hp and the protection's noise.

The buffer's input rating is the OPA140's (TI SBOS498, Absolute Maximum
Ratings): an input pin within 0.5 V of the rails, or beyond that at a pin
current of at most 10 mA. The clamp (BAV199) drops 0.86–0.97 V at 1–10 mA,
more than 0.5 V, so R_pin between the clamp node and the pin carries the
rating: with the pin's own steering diodes taken at zero drop (the worst
case), the pin current is at most the excursion beyond the rail / R_pin.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from circuitgen.analysis.bridge import bridge_sensitivity
from circuitgen.analysis.clamp import drive_range
from circuitgen.analysis.noise_budget import pos_noise_densities
from circuitgen.core.constants import KT4
from circuitgen.io.readback import BuiltBoard
from circuitgen.model.circuit import Circuit
from circuitgen.model.parts import INPUT_RATINGS, PARTS, DiodePair, InAmp, OpAmp, Reference
from circuitgen.model.roles import ina_gain
from circuitgen.sim.benches import FORCE_OPEN_CASES, PROTECTION_RISE_S
from circuitgen.sim.results import Results
from circuitgen.synth.board import board_hardware
from circuitgen.synth.channel import FAULT_CURRENT_MAX_A, FAULT_MARGIN, FAULT_STEP_V
from circuitgen.synth.force_detect import (FORCE_CABLE_F_PER_M, FORCE_CABLE_MAX_M, MARGIN_MIN,
                                           C_SENSOR_TOLERANCE, detector_figures)
from circuitgen.verify.checks import VerifyResult

__all__ = ["protection_checks", "bridge_input_checks", "fault_checks", "fault_trip_check",
           "fault_trip_levels", "force_open_checks", "PROTECTION_SOURCES", "FAULT_TRIPPED_MIN_V",
           "FAULT_WHOLE_MAX_V"]

#: the budget's sources that the input protection adds
PROTECTION_SOURCES = ("input protection resistors", "clamp leakage current noise")


def _between(ckt: Circuit, a: str, b: str) -> float:
    """The resistance of the resistors joining nets ``a`` and ``b`` directly,
    in parallel (inf without any)."""
    g = sum(1 / c.ohms_or_farads for c in ckt.components
            if c.kind == "R" and set(c.nodes) == {a, b} and c.ohms_or_farads > 0)
    return 1 / g if g > 0 else math.inf


def bridge_input_checks(board: BuiltBoard, res: VerifyResult) -> None:
    """protection.bridge_series_ohm: each bridge port's series resistance into
    the in-amps' node, as found (every resistor across it counted), against
    the band the design keeps it in: at least the design's value less its
    tolerance (the clamp's current is shared over it; a shorted or ÷10
    resistor leaves the in-amp pins on the clamp alone) and at most what the
    noise budget admits (noise.circuit_adds_pct holds that side too)."""
    ckt = board.circuit
    rec = {c["role"]: c for c in board.record["components"]}
    found = []
    for side, port in (("p", "SGP"), ("n", "SGN")):
        r, c = ckt.find(f"ina.rs_{side}"), ckt.find(f"ina.clamp_{side}")
        if r is None or c is None or f"ina.rs_{side}" not in rec:
            return
        found.append((_between(ckt, port, r.nodes[1]), r, rec[f"ina.rs_{side}"]))
    worst, r, want = min(found, key=lambda x: x[0] / float(x[2]["value_si"]))
    lo = float(want["value_si"]) * (1 - float(want.get("tolerance") or 0.0)) * (1 - 1e-9)
    hi_r = max(found, key=lambda x: x[0])
    res.add("protection.bridge_series_ohm", worst, lo,
            why=f"{r.ref} ({r.nodes[0]}–{r.nodes[1]}) {worst:.4g} Ω, at least the design's "
                f"{float(want['value_si']):.4g} Ω less its tolerance: the BAV199 clamps the in-amp "
                f"node and the resistor shares a fault's current with the pin's own diodes; "
                f"the largest side is {hi_r[0]:.4g} Ω (its noise: noise.circuit_adds_pct)")


#: FAULT's levels (V): tripped at least, whole at most. Tripped it is one
#: comparator's high output (VCC − 0.1 V) less a BAV199 drop (≈ 0.6 V at
#: 1.3 mA) into the 10 kΩ pull-down; whole it is the diodes' leakage (nA)
#: into 10 kΩ; a logic input reads either with volts to spare
FAULT_TRIPPED_MIN_V = 5.0
FAULT_WHOLE_MAX_V = 0.5


def fault_trip_levels(board: BuiltBoard) -> dict[str, float] | None:
    """The open-gauge comparator's trip level at the first in-amp's output
    (V), from the values read back: the comparator (gain 1 + R_f/R_g around
    its threshold) turns when the divided output R_b/(R_a + R_b)·sga reaches
    V_th·R_f/(R_g + R_f + R_th), V_th and R_th the Thevenin source of the
    reference's divider R_hi/R_lo (R_g and R_f load it); with every divider
    resistor at its tolerance corners (``lo``, ``hi``, and ``nominal``), the
    in-amp's swing and the most it gives in operation: half the swing
    (dc.ina_linear_untrimmed's limit) and the whole stroke's share, G1·S_b·
    (D_hi − D_lo)·k. None without the comparator."""
    ckt, d = board.circuit, board.design
    roles = ("fault.rth_hi", "fault.rth_lo", "fault.rsense_a", "fault.rsense_b")
    found = [ckt.find(r) for r in (*roles, "fault.rg", "fault.rf")]
    comps = [c for c in found if c is not None]
    if ckt.find("fault.cmp") is None or len(comps) < len(found):
        return None
    ref = PARTS[str(ckt.by_role("exc.ref").part)]
    assert isinstance(ref, Reference)
    rg, rf = (float(c.ohms_or_farads) for c in comps[4:])

    def level(rhi: float, rlo: float, ra: float, rb: float) -> float:
        v_th, r_th = ref.vout_v * rlo / (rhi + rlo), rhi * rlo / (rhi + rlo)
        return v_th * rf / (rg + rf + r_th) * (ra + rb) / rb

    base = [float(c.ohms_or_farads) for c in comps[:4]]
    tol = [float(c.tolerance or 0.0) for c in comps[:4]]
    corners = [level(*(v * (1 + s * t) for v, s, t in zip(base, signs, tol)))
               for signs in itertools.product((-1, 1), repeat=4)]
    ina = PARTS[str(ckt.by_role("ina.amp").part)]
    assert isinstance(ina, InAmp)
    swing = d.board.supply_v - ina.swing_v
    lo, hi = drive_range(d)
    stroke = abs(ina_gain(ckt) * bridge_sensitivity(d)) * (hi - lo) * d.plant.dc_gain_m_per_v
    return {"nominal": level(*base), "lo": min(corners), "hi": max(corners), "swing": swing,
            "operation": swing / 2 + stroke, "stroke": stroke}


def fault_trip_check(board: BuiltBoard, res: VerifyResult) -> None:
    """protection.fault_trip_margin_v: the trip level inside [the most the
    in-amp gives in operation, its swing], its resistors at their corners
    (:func:`fault_trip_levels`): below, a board in operation reads FAULT;
    above, an open gauge does not."""
    t = fault_trip_levels(board)
    if t is None:
        return
    res.figures["fault_trip"] = t
    margin = min(t["lo"] - t["operation"], t["swing"] - t["hi"])
    res.add("protection.fault_trip_margin_v", margin, 0.0,
            why=f"trip at the in-amp's output {t['nominal']:.4g} V ({t['lo']:.4g}–{t['hi']:.4g} V "
                f"at the divider resistors' tolerance); in operation at most half its swing "
                f"and the stroke's {t['stroke']:.3g} V = {t['operation']:.4g} V, an open gauge "
                f"drives it to its swing {t['swing']:.4g} V")


def fault_checks(board: BuiltBoard, sim: Results, res: VerifyResult) -> None:
    """protection.fault_*: the open-gauge detection (issue 19, item 4) in
    ngspice (deck fault_open): FAULT tripped with gauge 1, gauge 2 or both
    open, not tripped with the bridge whole."""
    got = {k.split(".", 1)[1]: v for k, v in sim.op.items() if k.startswith("fault.")}
    if not got:
        return
    res.figures["fault"] = got
    t = fault_trip_levels(board)
    thr = ("one comparator on the first in-amp's output" if t is None else
           f"one comparator on the first in-amp's output, tripping at {t['nominal']:.3g} V of "
           f"its {t['swing']:.3g} V swing")
    for tag in ("g1", "g2", "gu"):
        res.add(f"protection.fault_{tag}_v", got.get(f"fault_{tag}", float("nan")),
                FAULT_TRIPPED_MIN_V, why=f"{thr}: an open gauge puts ≥ 2.5 V across the bridge "
                                         "and the in-amps at their swing; tripped: the "
                                         "comparator at its high rail less a diode drop, into "
                                         "10 kΩ")
    res.add("protection.fault_nominal_v", got.get("fault_n", float("nan")), FAULT_WHOLE_MAX_V,
            why=f"{thr}: with the bridge whole the in-amp's output is its offset, far below, "
                "and FAULT the diodes' leakage")


#: the windows of decks fault_force_<case> that their FAULT figures are read
#: over: tripped, its least over the last 20 µs (two periods of the
#: detector's oscillation and more: the hold capacitor's ripple in it);
#: whole, its most over the run's second half (past the supplies' start-up
#: from rest)
FORCE_TRIP_WINDOW_S = 20e-6


def force_open_checks(board: BuiltBoard, sim: Results, res: VerifyResult) -> None:
    """protection.fault_force_*: the force sensor's presence detection
    (issue 19, item 4; synth.force_detect) in ngspice (deck fault_force):
    FAULT tripped with the sensor unplugged at the far end of the longest
    cable (its worst case unplugged), whole with it connected; and the detector's
    loop-gain margin from the parts as built."""
    ckt = board.circuit
    if ckt.find("fsd.amp") is None:
        return
    d = board.design
    fig = detector_figures(d, ckt)
    res.figures["force_detect"] = dict(fig)
    cable = FORCE_CABLE_MAX_M * FORCE_CABLE_F_PER_M
    how = (f"the detector's loop G·C_inj/(C_inj + C_node), G = {fig['gain_at_f_osc']:.4g} at "
           f"{fig['f_osc_hz'] / 1e3:.3g} kHz, C_inj = {fig['c_inj_f'] * 1e12:.3g} pF")
    res.add("protection.force_detect_margin", fig["margin"], MARGIN_MIN,
            why=f"{how}: connected (C_s − {100 * C_SENSOR_TOLERANCE:g} %, the peak |G|) "
                f"|L| = {fig['loop_gain_connected_max']:.3g}, unplugged at "
                f"{FORCE_CABLE_MAX_M:g} m of cable ({cable * 1e12:.0f} pF and the node's own) "
                f"|L| = {fig['loop_gain_disconnected_min']:.3g}: a factor {MARGIN_MIN:g} at "
                "least each way from the trip point |L| = 1")
    # a deck a case (sim.verification_decks: fault_force_c, fault_force_e)
    name = {"u": "open", "e": "cable", "c": "connected"}
    got: dict[str, float] = {}
    for k in FORCE_OPEN_CASES:
        tr = sim.traces.get(f"fault_force_{k}")
        if tr is None or k not in tr.signals:
            continue
        t = np.asarray(tr.t)
        last = t >= t[-1] - FORCE_TRIP_WINDOW_S
        half = t >= t[-1] / 2
        got[name[k]] = float(np.max(np.asarray(tr[k])[half]) if k == "c"
                             else np.min(np.asarray(tr[k])[last]))
    if not got:
        return
    res.figures["force_detect"].update({f"fault_{k}_v": v for k, v in got.items()})
    trip = (f"{how}: unplugged it oscillates and clips, a BAV199 pair holds FAULT at the "
            "OPA192's high level less two drops; tripped at least")
    # the worst unplugged case: at the far end of the longest cable (at the
    # board's connector, β is larger: tests/test_force_detect.py)
    res.add("protection.fault_force_open_v", got.get("cable", math.nan), FAULT_TRIPPED_MIN_V,
            why=f"{trip} (sensor unplugged at the far end of {FORCE_CABLE_MAX_M:g} m of cable, "
                f"{cable * 1e12:.0f} pF: the smallest loop gain unplugged)")
    res.add("protection.fault_force_connected_v", got.get("connected", math.nan),
            FAULT_WHOLE_MAX_V,
            why=f"{how}: connected at C_s − {100 * C_SENSOR_TOLERANCE:g} % the loop gain is "
                f"{fig['loop_gain_connected_max']:.3g}, nothing oscillates, the amplifier "
                "rests at 0 V and FAULT at the diodes' leakage")


def protection_checks(board: BuiltBoard, sim: Results, res: VerifyResult) -> None:
    d, ckt = board.design, board.circuit
    add = res.add
    bridge_input_checks(board, res)
    fault_trip_check(board, res)
    fault_checks(board, sim, res)
    force_open_checks(board, sim, res)
    vs = d.board.supply_v
    amp = ckt.by_role("force.amp")
    rating = INPUT_RATINGS.get(str(amp.part))
    rl, rp, clamp = (ckt.find(r) for r in ("force.rlimit", "force.rpin", "force.clamp"))
    r_lim = rl.ohms_or_farads if rl is not None else 0.0
    r_pin = rp.ohms_or_farads if rp is not None else 0.0
    # a deck a step (sim.verification_decks: protection_step_p, protection_step_n)
    tp, tn = sim.traces["protection_step_p"], sim.traces["protection_step_n"]
    i_peak = float(max(np.max(np.abs(tp["i_p"])), np.max(np.abs(tn["i_n"]))))
    pin = np.concatenate([tp["pin_p"], tn["pin_n"]])
    excursion = float(max(np.max(pin) - vs, -vs - np.min(pin), 0.0))
    clamp_v = float(max(np.max(tp["clamp_p"]) - vs, -vs - np.min(tn["clamp_n"]))) \
        if "clamp_p" in tp.signals else float("nan")
    hand_r = (FAULT_STEP_V - vs - clamp_v) / r_lim if r_lim > 0 else float("inf")
    # the presence detector's C_inj on FSENSE (synth.force_detect) carries the
    # step's displacement current into the OPA192's output, not into the
    # buffer's pin: at most C_inj·(step/rise + the OPA192's slew, its output
    # moving the other way)
    cinj = ckt.find("fsd.cinj")
    c_inj = cinj.ohms_or_farads if cinj is not None else 0.0
    det = PARTS[str(ckt.by_role("fsd.amp").part)] if cinj is not None else None
    slew = det.slew_v_per_s if isinstance(det, OpAmp) else 0.0
    i_cap = c_inj * (FAULT_STEP_V / PROTECTION_RISE_S + slew)
    hand = hand_r + i_cap
    beyond = rating.beyond_rail_v if rating else 0.0
    i_pin_max = rating.current_max_a if rating else 0.0
    pin_current = excursion / r_pin if r_pin > 0 else (0.0 if excursion <= beyond else math.inf)
    res.figures["protection"] = {
        "step_v": FAULT_STEP_V, "r_limit_ohm": r_lim, "r_pin_ohm": r_pin,
        "peak_current_a": i_peak, "hand_peak_current_a": hand,
        "hand_limit_current_a": hand_r, "hand_injection_current_a": i_cap,
        "clamp_beyond_rail_v": clamp_v, "pin_beyond_rail_v": excursion,
        "pin_current_bound_a": pin_current}
    add("protection.fault_current_a", i_peak, FAULT_CURRENT_MAX_A, reference=hand,
        step_v=FAULT_STEP_V,
        why=f"issue 9: at most {FAULT_CURRENT_MAX_A * 1e3:g} mA (the OPA140's input current "
            f"rule, SBOS498); hand value ({FAULT_STEP_V:g} V − {vs:g} V − V_F)/R_limit = "
            f"{hand_r * 1e3:.3g} mA with the clamp's V_F = {clamp_v:.3g} V and R_limit = "
            f"{r_lim:.4g} Ω, and at most {i_cap * 1e3:.3g} mA more in the presence "
            f"detector's C_inj during the {PROTECTION_RISE_S * 1e6:g} µs edge (into the "
            "OPA192's output, not the buffer's pin)")
    # held with the margin FAULT_MARGIN that R_limit is designed to
    i_pin_ok = i_pin_max / FAULT_MARGIN
    lim_v = max(beyond, i_pin_ok * r_pin)
    add("protection.fault_input_v", excursion, lim_v, step_v=FAULT_STEP_V,
        why=f"SBOS498 absolute maximum: within {beyond:g} V of the rails, or beyond that with "
            f"the pin current ≤ {i_pin_max * 1e3:g} mA, held here with the factor "
            f"{FAULT_MARGIN:g} of R_limit's design; through R_pin = {r_pin:.4g} Ω, the pin's "
            f"steering diodes at zero drop, that is {i_pin_ok * 1e3:g} mA·R_pin = "
            f"{i_pin_ok * r_pin:.3g} V (here the pin current is at most "
            f"{pin_current * 1e3:.3g} mA)")
    # DC: the clamp's guaranteed leakage and the buffer's bias current in R_b
    rb = ckt.value("force.rbias")
    diode = PARTS.get(str(clamp.part)) if clamp is not None else None
    ir_max = diode.ir_max_a if isinstance(diode, DiodePair) else 0.0
    ib = rating.ib_max_a if rating else 0.0
    v_dc = (ir_max + ib) * (rb + r_lim + r_pin)
    gh = abs(board.realized["g_h"]["realized"])
    op = PARTS[str(ckt.by_role("gain_h.amp").part)]
    assert isinstance(op, OpAmp)
    head_cm = vs - (rating.cm_below_pos_v if rating else 0.0)
    head_gh = (vs - op.swing_v) / gh if gh > 0 else math.inf
    add("protection.leakage_offset_v", v_dc, min(head_cm, head_gh),
        why=f"BAV199 I_R ≤ {ir_max * 1e9:g} nA (at 75 V, 25 °C) and OPA140 I_B ≤ "
            f"{ib * 1e12:g} pA in {rb:.3g} Ω: must stay inside the common-mode range "
            f"((V+) − {rating.cm_below_pos_v if rating else 0:g} V = {head_cm:.3g} V) and "
            f"leave the g_H stage ({gh:.3g}×) inside its swing ({head_gh:.3g} V at VF); "
            "the filter capacitor blocks it from POS")
    # the board's ESD pair on the FSENSE connector pin (synth.board) adds its
    # guaranteed leakage in the same resistance: the whole input inside the budget
    hwb = board_hardware(d, ckt)
    hw = hwb.circuit
    esd = [PARTS[str(c.part)] for c in hw.components if c.role.startswith("esd.fsense.")]
    esd_ir = max((p.ir_max_a for p in esd if isinstance(p, DiodePair)), default=0.0)
    v_board = v_dc + esd_ir * (rb + r_lim + r_pin)
    res.figures["protection"]["board_esd_ir_max_a"] = esd_ir
    add("protection.board_esd_offset_v", v_board, min(head_cm, head_gh),
        why=f"protection.leakage_offset_v with the board's ESD pair on the FSENSE connector "
            f"pin (BAV199, I_R ≤ {esd_ir * 1e9:g} nA): {v_board:.3g} V in the same "
            f"{rb + r_lim + r_pin:.4g} Ω (docs/board.md)")
    # the board's power entry (synth.board, docs/board.md): the TVS's clamp at its
    # rated current against every part on the net it clamps, and the analog rails
    # behind the LDOs while their inputs sit at that clamp, against the analog parts
    tvs = hwb.figures["tvs"]
    low_rail = min(tvs["per_rail"], key=lambda r: tvs["per_rail"][r]["lowest_v"])
    low = tvs["per_rail"][low_rail]
    add("protection.entry_tvs_clamp_v", tvs["vc_at_ipp_v"], low["lowest_v"],
        why=f"the entry's TVS {tvs['part']} clamps at {tvs['vc_at_ipp_v']:g} V at I_pp = "
            f"{tvs['ipp_a']:g} A (Littelfuse); the lowest absolute maximum on the net it "
            f"clamps ({low['net']}) is the {low['lowest_part']}'s {low['lowest_v']:g} V")
    worst = max(p["analog_rail_under_clamp_v"] for p in tvs["per_rail"].values())
    add("protection.analog_rail_under_clamp_v", worst, tvs["analog_lowest_abs_max_v"],
        why=f"each analog rail with its LDO's input at the clamp: the set point at the LDO's "
            f"worst accuracy, its line regulation over the step and "
            f"{tvs['line_transient_allowance_v']:g} V allowed for the line transient; against "
            f"the {tvs['analog_lowest_abs_max_part']}'s {tvs['analog_lowest_abs_max_v']:g} V")
    # f_hp: R_b with the clamp's leakage resistance (realized_figures)
    cs = d.force.capacitance_f
    f_rb = 1 / (2 * math.pi * rb * cs)
    f_hp = board.realized["f_hp"]["realized"]
    shift = 100 * (f_hp / f_rb - 1)
    res.figures["protection"]["f_hp_hz"] = f_hp
    res.figures["protection"]["f_hp_bias_only_hz"] = f_rb
    add("protection.f_hp_shift_pct", abs(shift), 1.0, reference=f_rb,
        why="the two diodes' leakage resistances (V_R/I_R,typ each, reverse biased by the "
            "rails) in parallel with R_b; 1 % would move the sensor's lead at f_c by 1 %")
    # noise: what the protection adds at POS at 100 Hz
    dens = pos_noise_densities(board, [100.0])
    tot2 = sum(float(v[0]) ** 2 for v in dens.values())
    prot2 = sum(float(dens[k][0]) ** 2 for k in PROTECTION_SOURCES if k in dens)
    added = 100 * (math.sqrt(tot2 / (tot2 - prot2)) - 1) if tot2 > prot2 else math.inf
    r_ser = r_lim + r_pin
    buf = PARTS[str(amp.part)]
    assert isinstance(buf, OpAmp)
    ratio = math.sqrt(KT4 * r_ser) / buf.en_white_v
    res.figures["protection"]["noise_added_at_100hz_pct"] = added
    res.figures["protection"]["series_noise_over_buffer_en"] = ratio
    add("protection.noise_added_pct", added, 2.0,
        why=f"a fifth of the 10 % the issue allows the whole circuit over the sensors; R_limit + R_pin = {r_ser:.4g} Ω give {ratio:.3g}× the buffer's e_n in the force "
            "path, which F_H and g_H carry to POS far below the bridge's own noise; the clamp's "
            "leakage noise is a fraction of the bias resistor's")
