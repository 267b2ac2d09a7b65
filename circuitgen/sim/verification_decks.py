"""The decks of a verification: every testbench of a board, its stimuli and
their timing (the 130 Hz triangles, the steps, the recovery from
saturation, the protection step), built from the circuit read back from a
build folder (:mod:`circuitgen.io.readback`); the tolerance corners of the
complementary filter are variants of that circuit made with
``Circuit.with_values``.
"""

from __future__ import annotations

from typing import Any

from circuitgen.analysis.clamp import clamp_figures, drive_range
from circuitgen.io.readback import BuiltBoard
from circuitgen.io.spice import CHANNEL, subckt_text
from circuitgen.model.circuit import Circuit
from circuitgen.model.design import Design
from circuitgen.model.parts import PARTS
from circuitgen.sim.actuator import nonlinear_decks
from circuitgen.sim.benches import (FORCE_OPEN_CASES, OPEN_GAUGE_CASES, PROTECTION_CASES,
                                    channel_deck, corners_deck, fault_deck, force_open_deck,
                                    loop_deck, protection_deck)
from circuitgen.sim.deck import Deck
from circuitgen.synth.channel import FAULT_STEP_V

__all__ = ["build_decks", "POS_LOAD_OHM", "estimate_vector", "TRI_HZ", "TRI_PERIODS", "TRI_MAX_STEP_S", "TRI_PP_M", "FULL_PP_M",
           "STEP_M", "STEP_T0", "FORCE_OPEN_STEP_S", "FORCE_OPEN_RUN_S", "STEP_MAX_STEP_S", "LONG_RUN_STEPS",
           "long_run_step_s", "step_end_s", "PROTECTION_T0",
           "PROTECTION_RUN", "protection_nodes", "tri_source", "full_triangle", "full_step",
           "FULL_STEP_T0", "TRI_STROKE_FRACTION", "recovery_times", "recovery_under_times",
           "RECOVERY_OVER", "amplifier_outputs", "vector_name", "ac_start_hz",
           "corner_variants"]

TRI_HZ = 130.0                          # Fig. 15: 130 Hz triangle
#: periods simulated: the open loop rings for 1/(ζ ω_p) ≈ 8 ms, so four; the
#: closed loop settles within one, so two; the full-range run needs its
#: first peaks only
TRI_PERIODS = {"triangle_open": 4, "triangle_closed": 2, "triangle_full": 1.5}
#: largest time step of each triangle deck: the open loop rings at the
#: lightly damped resonance (2.4 kHz, 417 µs) and is compared point by point
#: with python-control, so 2 µs; the closed loop damps it, and 4 µs (100 steps
#: a resonance period) moves its deviation p-p and RMS by ≤ 0.2 % (measured
#: on α = 7700 / f_c = 10, 3000 / 2, 30000 / 1, 50 / 0.6 against 2 µs)
TRI_MAX_STEP_S = {"triangle_open": 2e-6, "triangle_closed": 4e-6, "triangle_full": 4e-6}
#: largest time step of the step, full-range step and recovery decks (runs of
#: 20 ms and more, mostly the complementary filters' slow tails; ngspice
#: shortens its steps by itself where the clamp engages): 10 µs, 40 steps a
#: resonance period. Against 5 µs, on the same four designs: settling time
#: and recovery time ≤ 1 %, DRIVE's range 1 %, the clamp's hold error
#: 7.1 → 5.8 mV (α = 7700) and 8.9 → 11.5 mV (α = 30000) of its 30 mV limit
STEP_MAX_STEP_S = 10e-6
#: a longer run of those decks takes steps of at most its length over this
#: many, where that exceeds STEP_MAX_STEP_S: only the slow loops' runs (α
#: below ≈ 120 /s; at α = 7700 the longest, the recovery, is 17 ms). The
#: recovery run of α = 50 (0.97 s) in 24 µs steps rather than 10 µs:
#: 12.3 → 4.8 s of ngspice, limits.recovery_s moved by 1.3e-4 and the
#: clamp's hold error 8.86 → 8.64 mV of its 30 mV limit (5 µs against 10 µs
#: moved it by 20 %, above)
LONG_RUN_STEPS = 40000

TRI_PP_M = 600e-9                       # Fig. 15: 600 nm p-p
FULL_PP_M = 10e-6                       # §2: the 10 µm range
STEP_M = 100e-9                         # small-signal step
STEP_T0, STEP_RUN = 1e-3, 19e-3         # step at 1 ms, then at least 19 ms
STEP_RUN_MAX = 0.5                      # and at most 0.5 s (α ≥ 16 1/s settles in it)
#: the input-protection fault: the sensor's source steps at 0.1 ms, then
#: 2 ms (≈ 13 R_limit·C_s) are watched, in steps of at most 5 µs (ngspice
#: refines at the 1 µs edge itself; against 2 µs no protection figure moves
#: by 0.2 %)
PROTECTION_T0, PROTECTION_RUN = 1e-4, 2e-3
#: the force sensor's presence detection (decks fault_force_<case>): from
#: rest, the detector's loop (117.5 kHz, 8.5 µs a period) in steps of at most
#: 1 µs, for 0.15 ms: its build-up and the hold capacitor's charge (FAULT
#: ≥ 5 V 42 µs after the supplies' start, docs/stages.md) with 0.1 ms to spare
FORCE_OPEN_STEP_S, FORCE_OPEN_RUN_S = 1e-6, 0.15e-3


def long_run_step_s(t_end_s: float) -> float:
    """The step limit of a step, full-range step or recovery run lasting
    ``t_end_s``: :data:`STEP_MAX_STEP_S`, or ``t_end_s``/:data:`LONG_RUN_STEPS`
    when that is longer.

    >>> long_run_step_s(0.02), round(long_run_step_s(0.96779) * 1e6, 2)
    (1e-05, 24.19)
    """
    return max(STEP_MAX_STEP_S, t_end_s / LONG_RUN_STEPS)


def step_end_s(alpha: float) -> float:
    """End of the step run: at least 19 ms after the step, and 8 time
    constants 1/α of the loop's slowest pole (≈ −α with unity-sensitivity
    paths), so a slow loop is seen settled (e^−8 ≈ 0.03 %); at most 0.5 s,
    whatever a broken netlist's α is."""
    run = 8.0 / alpha if alpha > 0 else STEP_RUN_MAX
    return STEP_T0 + min(STEP_RUN_MAX, max(STEP_RUN, run))


def ac_start_hz(fc_hz: float) -> float:
    """Board-alone sweeps start at f_c/1000 (at most 0.01 Hz), so that each
    path is seen where its filter has left it (F_L = 1 within 0.06°)."""
    return min(0.01, fc_hz / 1000)


def tri_source(amp_v: float, f0: float, offset_v: float = 0.0) -> str:
    """A triangle of amplitude ``amp_v`` about ``offset_v``, starting there
    and rising, repeated."""
    per = 1 / f0
    o = offset_v
    return (f"PWL(0 {o:.9g} {per / 4:.9g} {o + amp_v:.9g} {3 * per / 4:.9g} {o - amp_v:.9g} "
            f"{per:.9g} {o:.9g}) r=0")


#: the full-range triangle spans at most this fraction of the stroke
#: [hv_output_min_v, hv_output_max_v]/hv_gain, centred in it
TRI_STROKE_FRACTION = 0.8
#: the full-range step runs from this fraction of the stroke above its bottom
#: to the same below its top
FULL_STEP_INSET = 0.05
FULL_STEP_T0 = 2e-3


def full_triangle(d: Design) -> tuple[float, float]:
    """(p-p in m, centre in V at DRIVE) of the full-range triangle: 10 µm
    (§2) about the middle of the stroke, or TRI_STROKE_FRACTION of the
    stroke when that is shorter."""
    lo, hi = drive_range(d)
    return min(FULL_PP_M, TRI_STROKE_FRACTION * (hi - lo) * d.plant.dc_gain_m_per_v), (lo + hi) / 2


#: the recovery run's reference: mid-range, then this fraction of the
#: stroke beyond its top, then mid-range again; then as far beyond its
#: bottom, then mid-range again (each clamp engaged and left once)
RECOVERY_OVER = 0.25


def recovery_times(alpha: float) -> tuple[float, float, float, float]:
    """(t_over, t_back, t_end, settle limit) of the recovery-from-saturation
    run: REF beyond the range from FULL_STEP_T0 for max(2 ms, 8/α) (DRIVE
    reaches the clamp and stays there), back to mid-range at t_back; the
    position must settle within max(5 ms, 16/α) after it (the loop's slowest
    pole is ≈ −α, and 16 time constants cover ln(stroke/band) with margin;
    at high α the lightly damped loop rings after a large step for a few
    ms, as the full-range step does). Then the same below the range
    (:func:`recovery_under_times`), and the run ends 1 ms after that
    second limit."""
    a = alpha if alpha > 0 else 1.0
    hold = min(0.2, max(2e-3, 8.0 / a))
    limit = min(0.5, max(5e-3, 16.0 / a))
    t_back = FULL_STEP_T0 + hold
    return FULL_STEP_T0, t_back, t_back + 2 * limit + hold + 1e-3, limit


def recovery_under_times(alpha: float) -> tuple[float, float]:
    """(t_under, t_back): REF below the range from t_under (the first
    excursion's t_back + its settle limit) for as long, back at t_back."""
    t_over, t_back, _end, limit = recovery_times(alpha)
    t_under = t_back + limit
    return t_under, t_under + (t_back - t_over)


def full_step(d: Design, ckt: Circuit | None = None) -> tuple[float, float]:
    """(bottom, top) in V at DRIVE of the full-range step: FULL_STEP_INSET
    of the range inside each end, and inside the DRIVE clamps' thresholds
    (their tolerance's inner corner) when ``ckt`` has a clamp whose window
    is narrower (at high α, where the clamp's gain is small): the loop must
    be able to settle there without a clamp conducting."""
    lo, hi = drive_range(d)
    bottom, top = lo + FULL_STEP_INSET * (hi - lo), hi - FULL_STEP_INSET * (hi - lo)
    cf = clamp_figures(d, ckt) if ckt is not None else None
    if cf is not None:
        w_lo, w_hi = (v * cf.get("iso_gain", 1.0) for v in cf["window_v"])
        bottom, top = max(bottom, w_lo), min(top, w_hi)
    return bottom, top


def amplifier_outputs(circuit: Circuit) -> dict[str, str]:
    """{reference: output node} of every amplifier with an OUT pin."""
    out = {}
    for c in circuit.components:
        if c.kind == "U" and c.part in PARTS and hasattr(PARTS[c.part], "swing_v"):
            out[c.ref] = c.nodes[PARTS[c.part].pins.index("OUT")]
    return out


def estimate_vector(ckt: Circuit, inst: str = "1", suffix: str = "") -> str:
    """The vector of the loop's position estimate, the POS buffer's output
    (pos_l, which the difference amplifier reads; the POS port behind the
    monitor on a board without one): the stage figures are the loop's, not
    the monitor's (whose extra buffer adds 0.6° at 100 kHz)."""
    buf = ckt.find("pos.amp")
    node = buf.nodes[2] if buf is not None else "POS"
    if node.upper() in ckt.ports:
        return f"{node.lower()}{suffix}"
    return f"x{inst}.{node.lower()}"


def vector_name(node: str, ports: tuple[str, ...], inst: str = "1") -> str:
    """ngspice's vector of a channel node seen from the deck."""
    return node.lower() if node.upper() in ports else f"x{inst}.{node.lower()}"


def protection_nodes(circuit: Circuit) -> dict[str, str]:
    """{name: node} of the force input: ``pin`` (the buffer's +IN),
    ``clamp`` (the clamp's CA, when there is one), ``vf`` (the output)."""
    out = {}
    for role, key, pin in (("force.amp", "pin", "+IN"), ("force.amp", "vf", "OUT"),
                           ("force.clamp", "clamp", "CA")):
        c = circuit.find(role)
        if c is not None and c.part in PARTS and pin in PARTS[c.part].pins:
            out[key] = c.nodes[PARTS[c.part].pins.index(pin)]
    return out


def corner_variants(circuit: Circuit) -> list[tuple[str, str, str, tuple[str, ...], tuple[int, int]]]:
    """The filter's R and C at the four ends of their tolerances."""
    r = circuit.by_role("filter.r")
    c = circuit.by_role("filter.c")
    out = []
    for rs in (-1, 1):
        for cs in (-1, 1):
            key = f"r{'mp'[rs > 0]}c{'mp'[cs > 0]}"
            var = circuit.with_values({r.ref: r.ohms_or_farads * (1 + rs * (r.tolerance or 0.0)),
                                       c.ref: c.ohms_or_farads * (1 + cs * (c.tolerance or 0.0))})
            name = f"{CHANNEL}_{key}"
            out.append((key, subckt_text(var, name, [f"* filter corner {key}"]), name,
                        circuit.ports, (rs, cs)))
    return out


#: the load on the POS monitor in the closed-loop deck (issue 19: a 50 Ω
#: termination leaves the position as it was; verify's loop.pos_monitor_load_pct)
POS_LOAD_OHM = 50.0


def build_decks(board: BuiltBoard) -> tuple[list[Deck], dict[str, Any]]:
    """Every deck of the verification, in run order: list of (Deck, extract)."""
    d, ckt, folder = board.design, board.circuit, board.folder
    ports = ckt.ports
    f_lo = ac_start_hz(d.fc_hz)
    spec = d.spec
    nz = f"dec 20 {spec.noise_band_min_hz:g} {spec.noise_band_max_hz:g} 1"
    ac_ch = f".ac dec 40 {f_lo:.6g} 100k"
    ac_loop = ".ac dec 200 1 100k"
    outs = amplifier_outputs(ckt)
    vout = {ref: vector_name(n, ports) for ref, n in outs.items()}
    pscale = d.plant.dc_gain_m_per_v
    decks = []
    amp_v = [f"v({v})" for v in vout.values()]
    op_v = sorted(set(amp_v) | {"v(sgexc)", "v(sgp)", "v(sgn)", "v(x1.vref)"})
    decks.append(channel_deck(
        "channel_ref", "REF to DRIVE with DRIVE open: the integrator", folder, d, ports,
        [".op", ac_ch], ref_ac=1.0,
        saves=sorted(set(op_v) | {"v(ref)", "v(pos)", "v(drive)", f"v({estimate_vector(ckt)})"})))
    decks.append(channel_deck(
        "channel_strain", "displacement to the gauges to POS, board alone", folder, d, ports,
        [ac_ch, f".noise v(x1.sg) VD {nz}"], displacement="strain"))
    decks.append(channel_deck(
        "channel_force", "displacement to the force sensor to POS, board alone", folder, d, ports,
        [ac_ch, f".noise v(x1.vf) VD {nz}"], displacement="force"))
    variants = corner_variants(ckt)
    decks.append(corners_deck(
        "filter_corners", "the filter's R and C at their tolerance corners", folder, d,
        [v[:4] for v in variants], [ac_ch],
        saves=[f"v({estimate_vector(ckt, f'{k}{p}', f'_{k}{p}')})" for k, *_ in variants
               for p in "sf"]
        + [f"v(fsense_{k}f)" for k, *_ in variants]))
    decks.append(loop_deck(
        "loop_closed", f"closed loop through the plant, POS into {POS_LOAD_OHM:g} Ohm: REF to "
        "d, noise", folder, d, ports,
        [ac_loop, f".noise v(PD) VREF {nz}"], pos_load_ohm=POS_LOAD_OHM))
    # one .noise per deck: ngspice 39 runs two .noise cards of a deck last first
    decks.append(loop_deck(
        "loop_noise_pos", "closed loop: noise at POS", folder, d, ports,
        [f".noise v(POS) VREF {nz}"]))
    decks.append(loop_deck(
        "loop_open", "the plant alone, DRIVE to d and force-sensor voltage", folder, d, ports,
        [ac_loop], closed=False, saves=["v(pd)", "v(drive)", "v(pvf)"]))
    decks.append(loop_deck(
        "gauge_probe", "closed loop: a 1 V source in series with gauge 1, to d", folder, d, ports,
        [f".ac dec 20 {spec.noise_band_min_hz:g} {spec.noise_band_max_hz:g}"], ref="DC 0",
        gauge_probe=True, saves=["v(pd)"]))
    step_v = STEP_M / pscale
    t_step_end = step_end_s(board.realized['alpha']['realized'])
    h_step = long_run_step_s(t_step_end)
    decks.append(loop_deck(
        "step", f"closed loop: {STEP_M * 1e9:g} nm step at {STEP_T0 * 1e3:g} ms", folder, d,
        ports, [f".tran {h_step:g} {t_step_end:.6g} 0 {h_step:g} uic"],
        ref=f"PULSE(0 {step_v:.9g} {STEP_T0:g} 1u 1u 1 2)",
        saves=["v(pd)", "v(ref)"] + amp_v))
    per = 1 / TRI_HZ
    # every transient starts from rest (uic: all nodes at 0 V, the supplies
    # on): a start-up, which a stage with positive feedback does not survive
    full_pp, mid = full_triangle(d)
    for name, pp, closed, centre in (("triangle_open", TRI_PP_M, False, 0.0),
                                     ("triangle_closed", TRI_PP_M, True, 0.0),
                                     ("triangle_full", full_pp, True, mid)):
        decks.append(loop_deck(
            name, f"{TRI_HZ:g} Hz triangle, {pp * 1e9:g} nm p-p about {centre:g} V, "
                  f"{'closed' if closed else 'open'} loop", folder, d, ports,
            [f".tran {TRI_MAX_STEP_S[name]:g} {TRI_PERIODS[name] * per:g} 0 "
             f"{TRI_MAX_STEP_S[name]:g} uic"],
            ref=tri_source(pp / 2 / pscale, TRI_HZ, centre), closed=closed,
            saves=["v(pd)"] + (amp_v + ["v(drive)"] if closed else [])))
    bottom, top = full_step(d, ckt)
    end = FULL_STEP_T0 + t_step_end - STEP_T0
    h_full = long_run_step_s(end)
    decks.append(loop_deck(
        "full_step", f"closed loop: full-range step {bottom:.3g} V to {top:.3g} V at "
                     f"{FULL_STEP_T0 * 1e3:g} ms", folder, d, ports,
        [f".tran {h_full:g} {end:.6g} 0 {h_full:g} uic"],
        ref=f"PULSE({bottom:.9g} {top:.9g} {FULL_STEP_T0:g} 1u 1u 1 2)",
        saves=["v(pd)", "v(ref)", "v(drive)"] + amp_v))
    lo, hi = drive_range(d)
    t_over, t_back, t_end, _lim = recovery_times(board.realized['alpha']['realized'])
    t_under, t_back2 = recovery_under_times(board.realized['alpha']['realized'])
    h_rec = long_run_step_s(t_end)
    over = hi + RECOVERY_OVER * (hi - lo)
    under = lo - RECOVERY_OVER * (hi - lo)
    decks.append(loop_deck(
        "recovery", f"closed loop: REF {mid:.3g} V, {over:.3g} V (beyond the range) from "
                    f"{t_over * 1e3:g} ms, back at {t_back * 1e3:.4g} ms, {under:.3g} V from "
                    f"{t_under * 1e3:.4g} ms, back at {t_back2 * 1e3:.4g} ms", folder, d, ports,
        [f".tran {h_rec:g} {t_end:.6g} 0 {h_rec:g} uic"],
        ref=f"PWL(0 {mid:.9g} {t_over:.9g} {mid:.9g} {t_over + 1e-6:.9g} {over:.9g} "
            f"{t_back:.9g} {over:.9g} {t_back + 1e-6:.9g} {mid:.9g} "
            f"{t_under:.9g} {mid:.9g} {t_under + 1e-6:.9g} {under:.9g} "
            f"{t_back2:.9g} {under:.9g} {t_back2 + 1e-6:.9g} {mid:.9g})",
        saves=["v(pd)", "v(ref)", "v(drive)"] + amp_v))
    # the benches of several cases: a deck a case (Deck.group)
    pnodes = protection_nodes(ckt)
    for tag, sign in PROTECTION_CASES.items():
        decks.append(protection_deck(
            f"protection_step_{tag}", f"input protection: {'+' if sign > 0 else '−'}"
            f"{FAULT_STEP_V:g} V step of the force sensor's source behind its capacitance",
            folder, d, ports, [f".tran 1u {PROTECTION_T0 + PROTECTION_RUN:g} 0 5u"],
            step_v=FAULT_STEP_V, t_step=PROTECTION_T0,
            nodes=[n for n in pnodes.values() if n.upper() not in ports], cases=(tag,),
            group="protection_step"))
    if "FAULT" in ports:
        for tag, (what, _opened) in OPEN_GAUGE_CASES.items():
            decks.append(fault_deck(
                f"fault_open_{tag}", f"open-gauge detection: FAULT with the {what} (DRIVE open)",
                folder, d, ports, [".op"], cases=(tag,), group="fault_open"))
    if ckt.find("fsd.amp") is not None and "FAULT" in ports:
        # the two worst cases (at the connector the loop gain is larger)
        for tag in ("c", "e"):
            decks.append(force_open_deck(
                f"fault_force_{tag}", f"force-sensor presence detection: FAULT with the "
                f"{FORCE_OPEN_CASES[tag]} (DRIVE open)", folder, d, ports,
                [f".tran {FORCE_OPEN_STEP_S:g} {FORCE_OPEN_RUN_S:g} 0 {FORCE_OPEN_STEP_S:g} uic"],
                cases=(tag,), group="fault_force"))
    # the paper's nonlinear tests (Figs. 16, 17) when the design has the
    # actuator's hysteresis or creep
    nl = nonlinear_decks(board)
    decks += nl
    return decks, {"vout": vout, "variants": variants, "nonlinear": {dk.name for dk in nl},
                   "protection": pnodes}


