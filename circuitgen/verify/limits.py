"""Checks on the actuator and amplifier limits (issue 9, point 3): DRIVE
inside the HV amplifier's input range in every closed-loop transient, the
full-range step, the mid-range triangle."""

from __future__ import annotations

import numpy as np

from circuitgen.analysis.clamp import CABLE_F, R_ISO_MIN, clamp_figures, drive_range, iso_gain
from circuitgen.core.constants import VT
from circuitgen.io.readback import BuiltBoard
from circuitgen.model import ideal
from circuitgen.model.parts import PARTS, DiodePair
from circuitgen.sim.results import Results, Trace
from circuitgen.sim.verification_decks import (FULL_STEP_T0, TRI_STROKE_FRACTION, full_step,
                                               full_triangle, recovery_times,
                                               recovery_under_times)
from circuitgen.verify.checks import VerifyResult

# python-control is imported inside the functions that use it: with scipy.signal and
# matplotlib it takes about a second, which `circuitgen --help`, a build without
# verify and a worker process need not pay
__all__ = ["limits_checks", "DRIVE_DECKS", "value_limits_checks"]

#: closed-loop transients whose DRIVE must stay in range (the DRIVE clamp
#: holds it there even with REF beyond the range: full_step, recovery)
DRIVE_DECKS = ("step", "triangle_closed", "triangle_full", "full_step", "recovery")
#: the recovery run settles when the position stays within this fraction of
#: the stroke of its final value (the full-range step's 2 %)
RECOVERY_BAND = 0.02
#: the clamp diodes' worst-case leakage may move the stage by at most this
#: (an ERR of I_leak·R_i, servoed like an offset at the summing node)
LEAK_POSITION_MAX_M = 1e-9
#: the engaged clamp: DRIVE within this of its static level for the ERR of
#: the moment (limits.clamp_hold_error_v) from HOLD_SETTLE_S after it engages
HOLD_ERROR_MAX_V = 0.03
HOLD_SETTLE_S = 20e-6


def limits_checks(board: BuiltBoard, sim: Results, res: VerifyResult) -> None:
    d = board.design
    add = res.add
    lo, hi = drive_range(d)
    worst, where = np.inf, ""
    for name in DRIVE_DECKS:
        tr = sim.traces.get(name)
        if tr is None or "drive" not in tr.signals:
            continue
        x = tr["drive"]
        m = float(min(np.min(x) - lo, hi - np.max(x)))
        if m < worst:
            worst, where = m, f"{name}: DRIVE {np.min(x):.4g} V … {np.max(x):.4g} V"
    add("limits.drive_range_v", worst, 0.0, lo=lo, hi=hi,
        why=f"[hv_output_min_v, hv_output_max_v]/hv_gain; tightest {where}")
    value_limits_checks(board, res)
    # full-range step: settles inside the range
    _full_step_checks(board, sim, res, lo, hi, worst)


def value_limits_checks(board: BuiltBoard, res: VerifyResult) -> None:
    """The limits checks that follow from the values alone: DRIVE's
    isolation resistor and the clamp's levels, window, phase margin and
    leakage."""
    add = res.add
    # the cable: a rule on R_iso (the macro-model cannot show the instability)
    iso = board.circuit.find("drive.riso")
    if iso is not None:
        add("limits.drive_isolation_ohm", iso.ohms_or_farads, R_ISO_MIN, ref=iso.ref,
            cable_nf=CABLE_F * 1e9,
            why=f"at least {R_ISO_MIN:g} Ω: the OPA192's overshoot into a capacitive load stays "
                "under 25 % (circuitgen.analysis.clamp.R_ISO_MIN, a value read from TI's curves in a "
                "secondary source); its gain error into the HV input is in the realized α")
    _clamp_checks(board, res)


def _full_step_checks(board: BuiltBoard, sim: Results, res: VerifyResult, lo: float,
                      hi: float, worst: float) -> None:
    import control
    d = board.design
    add = res.add
    bottom, top = full_step(d, board.circuit)
    st = sim.traces["full_step"]
    t, x = st.t, st["d"]
    target = top * d.plant.dc_gain_m_per_v
    size = (top - bottom) * d.plant.dc_gain_m_per_v
    late = t >= t[-1] - 1e-3
    # against python-control's response of the model as built to the same REF
    # (from rest: the deck starts with uic at REF = bottom): a slow design's
    # linear tail (f_c near f_hp) is the design's, not a limit's; what the
    # limits and a wound-up integrator add shows as the difference
    a_b, est = ideal.as_built(board.realized)
    gcl, _ = ideal.closed_loop(d, a_b, **est)
    tu = np.linspace(0.0, float(t[-1]), 8001)
    u = np.where(tu >= FULL_STEP_T0, top, bottom)
    y = control.forced_response(ideal.balanced(gcl), tu, u).outputs
    err = float(np.max(np.abs(x[late] - np.interp(t[late], tu, y))) / size * 100)
    res.figures["full_step_python_control_final_m"] = float(y[-1])
    bad = np.where((np.abs(x - target) > 0.02 * size) & (t >= FULL_STEP_T0))[0]
    t_settle = float(t[bad[-1]] - FULL_STEP_T0) if len(bad) else 0.0
    drv = st["drive"]
    over = float(max(np.max(drv) - hi, lo - np.min(drv)))
    pp, mid = full_triangle(d)
    stroke = (hi - lo) * d.plant.dc_gain_m_per_v
    res.figures["limits"] = {**res.figures.get("limits", {}), "drive_range_v": [lo, hi],
                             "drive_margin_v": worst, "full_step_v": [bottom, top],
                             "full_step_settling_s": t_settle, "triangle_pp_m": pp,
                             "triangle_centre_v": mid, "stroke_m": stroke,
                             "full_step_drive_v": [float(np.min(drv)), float(np.max(drv))]}
    add("limits.full_step_drive_peak_v", over, 0.0,
        why=f"DRIVE {np.min(drv):.4g} V … {np.max(drv):.4g} V for [{lo:g}, {hi:g}] V: the DRIVE "
            "clamp (circuitgen.analysis.clamp) stops the integrator's overshoot (without it 11.9 V "
            "on the reference design)")
    # the loop's own linear tail at the end of the full step (python-control,
    # as a fraction of the step): f_c near f_hp leaves one (α = 50, f_c = 0.6)
    tail = abs(float(y[-1]) - target) / size
    _recovery_checks(board, sim, res, lo, hi, tail)
    add("limits.full_step_final_error_pct", err, 2.0, bottom=bottom, top=top,
        why=f"the stroke less 5 % at each end (and inside the DRIVE clamps' thresholds); the model as built (linear) gives the step's "
            f"own tail, the limits and any windup the difference; within 2 % of the target "
            f"{t_settle * 1e3:.3g} ms after the step; DRIVE inside the range is "
            "limits.drive_range_v")
    add("limits.triangle_pp_m", pp, min(10e-6, stroke), mid=mid,
        why=(f"the stroke {stroke * 1e6:.3g} µm is shorter than the 10 µm range (§2): "
             f"{TRI_STROKE_FRACTION:.0%} of it is tested" if pp < 10e-6 else
             "the 10 µm range of §2 fits in the stroke")
        + "; its headroom is transient.full_range_headroom_v, DRIVE limits.drive_range_v")


def _recovery_checks(board: BuiltBoard, sim: Results, res: VerifyResult, lo: float, hi: float,
                     tail: float = 0.0) -> None:
    """REF beyond the range's top, back to mid-range, then beyond its
    bottom and back: DRIVE stays clamped and the position settles within
    the limit of recovery_times after each return."""
    d = board.design
    tr = sim.traces.get("recovery")
    if tr is None:
        return
    alpha = board.realized["alpha"]["realized"]
    t_over, t_back, _end, limit = recovery_times(alpha)
    t_under, t_back2 = recovery_under_times(alpha)
    t, x = tr.t, tr["d"]
    mid = (lo + hi) / 2
    target = mid * d.plant.dc_gain_m_per_v
    band = RECOVERY_BAND * (hi - lo) * d.plant.dc_gain_m_per_v
    recs, helds, bands = [], [], []
    for t_ret, t_next in ((t_back, t_under), (t_back2, np.inf)):
        held = float(np.mean(tr["drive"][(t >= t_ret - 0.5e-3) & (t < t_ret)]))
        # the band, widened by the linear tail the full step shows (python-
        # control) scaled to this return's step from the clamp to mid-range
        b = band + tail * abs(held - mid) * d.plant.dc_gain_m_per_v
        bad = np.where((np.abs(x - target) > b) & (t >= t_ret) & (t < t_next))[0]
        recs.append(float(t[bad[-1]] - t_ret) if len(bad) else 0.0)
        helds.append(held)
        bands.append(b)
    t_rec = max(recs)
    res.figures["limits"] = {**res.figures.get("limits", {}), "recovery_s": t_rec,
                             "recovery_top_bottom_s": recs, "recovery_limit_s": limit,
                             "recovery_band_m": bands,
                             "recovery_clamped_drive_v": helds}
    _hold_check(board, res, tr, ((t_over, t_back), (t_under, t_back2)))
    res.add("limits.recovery_s", t_rec, limit, mid=mid, back_ms=t_back * 1e3,
            back2_ms=t_back2 * 1e3, band=RECOVERY_BAND,
            why=f"DRIVE held at {helds[0]:.4g} V / {helds[1]:.4g} V by the clamps before REF "
                f"returns, settled in {recs[0] * 1e3:.3g} ms / {recs[1] * 1e3:.3g} ms to "
                f"{bands[0] * 1e9:.4g} nm / {bands[1] * 1e9:.4g} nm (2 % of the stroke and the "
                f"loop's own linear tail, {tail:.2%} of the full step by python-control, "
                "scaled to the return) "
                "(anti-windup: the integrator stops at the clamp, so it leaves it at once); "
                f"limit max(5 ms, 16/α), the loop's slowest pole being ≈ −α (the full-range "
                f"step settles to 2 % in {res.figures['limits'].get('full_step_settling_s', 0) * 1e3:.3g} "
                "ms); DRIVE in range is limits.drive_range_v")


def _hold_check(board: BuiltBoard, res: VerifyResult, tr: Trace,
                spans: tuple[tuple[float, float], tuple[float, float]]) -> None:
    """While the recovery run holds DRIVE at a clamp (``spans``: the upper's
    and the lower's (start, end) of REF beyond the range), the clamp loop
    (clamp amplifier → R_s → diode → int_n → integrator → drv_o) must sit
    at its static level for the ERR of the moment: D_th ± (V_F(I) +
    I·R_s)/G with I = |ERR|/R_i, the junction's law for V_F. A clamp loop
    that rang or oscillated would leave it; the plant's own ringing only
    moves ERR, which the level follows."""
    ckt = board.circuit
    cf = clamp_figures(board.design, ckt)
    err_amp = ckt.find("err.amp")
    if cf is None or err_amp is None or err_amp.ref not in tr.signals:
        return
    ri = ckt.value("int.r")
    t, drive, err = tr.t, tr["drive"], tr[err_amp.ref]
    iso = iso_gain(board.design, ckt.value("drive.riso"))
    lo, hi = drive_range(board.design)
    worst, total = 0.0, 0
    info: list[str] = []
    for side, sign, (t0, t1) in (("hi", 1, spans[0]), ("lo", -1, spans[1])):
        c = cf[side]
        dio = next((k for k in ckt.components if k.role == f"clamp_{side}.diode"), None)
        found = PARTS.get(str(dio.part)) if dio is not None else None
        dp = found if isinstance(found, DiodePair) else None
        # ERR < 0 pushes drv_o up (the upper clamp's current), ERR > 0 down
        i = np.maximum(-sign * err, 0.0) / ri
        # engaged: DRIVE beyond the threshold while the ERR current needs the
        # clamp (the plant's ringing makes ERR reverse now and then: the clamp
        # lets go and takes over again); each engagement is given HOLD_SETTLE_S
        on = ((t >= t0) & (t < t1) & (sign * drive >= sign * c["threshold_v"] * iso)
              & (i > 0))
        rise = np.flatnonzero(on & ~np.concatenate(([False], on[:-1])))
        if dp is None or not len(rise):     # never engaged: not the designed levels
            worst, info = hi - lo, info + [f"{side}: never engaged (the span counted)"]
            continue
        vf = dp.n * VT * np.log1p(i / dp.is_a) + i * dp.rs_ohm
        level = (c["threshold_v"] + sign * (vf + i * c["rs_ohm"]) / c["gain"]) * iso
        gap = np.abs(drive - level)
        # each engagement counts from the first sample at its level (DRIVE
        # approaches it at the integrator's slope: α·|ERR|, slow at low α)
        fall = np.flatnonzero(on & ~np.concatenate((on[1:], [False])))
        win = np.zeros_like(on)
        for r0, r1 in zip(rise, fall):
            at = np.flatnonzero(gap[r0:r1 + 1] <= HOLD_ERROR_MAX_V / 3)
            if len(at):
                k0 = r0 + at[0]
                win[k0:r1 + 1] = t[k0:r1 + 1] >= t[k0] + HOLD_SETTLE_S
        dev = float(np.max(gap[win])) if np.any(win) else hi - lo
        worst = max(worst, dev)
        total += len(rise)
        info.append(f"{side} {dev * 1e3:.3g} mV, first at {t[rise[0]] * 1e3:.4g} ms")
    res.figures["limits"] = {**res.figures.get("limits", {}), "clamp_hold_error_v": worst}
    res.add("limits.clamp_hold_error_v", worst, HOLD_ERROR_MAX_V,
            why=f"level D_th ± (V_F(I) + I·R_s)/G, I = |ERR|/R_i (junction law), from "
                f"{HOLD_SETTLE_S * 1e6:g} µs after DRIVE first comes within "
                f"{HOLD_ERROR_MAX_V / 3 * 1e3:g} mV of it in each engagement ({total} in all; "
                + "; ".join(info) + ") until REF returns: the engaged clamp loop is stable "
                "(a ringing or oscillating one leaves its level); the op-amps' finite gain "
                "and the model's junction at 27 °C make the rest")


def _clamp_checks(board: BuiltBoard, res: VerifyResult) -> None:
    """The clamp levels worst case (tolerances, V_F, the largest ERR
    current) inside the range, its loop's phase margin, and the diodes'
    leakage as a position error."""
    cf = clamp_figures(board.design, board.circuit)
    if cf is None:
        have = sorted(c.role for c in board.circuit.components if c.role.startswith("clamp_"))
        if have:                        # a clamp read back without all its parts
            res.add("limits.clamp_margin_v", -float(np.diff(drive_range(board.design))[0]), 0.0,
                    why="minus the span: the clamp read back lacks some of its resistors (found "
                        + ", ".join(have) + "): its levels are not the designed ones")
        return
    res.figures["limits"] = {**res.figures.get("limits", {}), "clamp": cf}
    m = min(cf["hi"]["margin_v"], cf["lo"]["margin_v"])
    res.add("limits.clamp_margin_v", m, 0.0,
            why=f"levels {cf['lo']['level_worst_v']:.4g} V / {cf['hi']['level_worst_v']:.4g} V "
                "at full overdrive with the reference's and the 0.1 % resistors' tolerance, "
                "V_F ≤ 1 V and the largest ERR current (circuitgen.analysis.clamp.clamp_figures); the design "
                "keeps 1 % of the span (circuitgen.analysis.clamp.MARGIN_FRACTION)")
    # the full-range triangle (80 % of the stroke about mid-range) must fit
    # between the thresholds (their tolerance's inner corners): the clamp
    # may not take stroke the loop is asked to use
    pp, mid = full_triangle(board.design)
    half = pp / 2 / board.design.plant.dc_gain_m_per_v
    iso = cf.get("iso_gain", 1.0)
    w_lo, w_hi = (v * iso for v in cf["window_v"])
    room = min(w_hi - (mid + half), (mid - half) - w_lo)
    res.add("limits.clamp_window_v", room, 0.0,
            why=f"thresholds {w_lo:.4g} V / {w_hi:.4g} V at DRIVE, triangle {mid - half:.4g} V "
                f"… {mid + half:.4g} V ({pp * 1e6:.3g} µm p-p about {mid:.3g} V): the clamp "
                "leaves the loop the stroke it is tested on")
    pm = min(cf["hi"]["phase_margin_deg"], cf["lo"]["phase_margin_deg"])
    res.add("limits.clamp_phase_margin_deg", pm, 45.0,
            why=f"crossovers {cf['lo']['crossover_hz']:.3g} Hz / {cf['hi']['crossover_hz']:.3g} "
                "Hz against the clamp amplifiers' closed-loop poles GBW/G'")
    if "leak_position_max_m" in cf:
        res.add("limits.clamp_leak_position_m", cf["leak_position_max_m"], LEAK_POSITION_MAX_M,
                why=f"2 × {cf['leak_max_a'] / 2:.3g} A (BAV199 max. at 75 V) × R_i × the "
                    "plant's m per V at DRIVE: servoed like an offset at the summing node, "
                    "the stage moves by it")
