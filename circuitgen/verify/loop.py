"""Checks on the closed loop through the plant: ngspice against the
python-control model of the board as built, stability (a step and every
amplifier's output inside its swing), the operating point, the triangle
tracking and the full-range headroom."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from circuitgen.analysis.clamp import rests_at_rail
from circuitgen.analysis.response import deviation, dominant_fit, response_metrics, tri_wave
from circuitgen.io.readback import BuiltBoard
from circuitgen.model import ideal
from circuitgen.model.figures import figure
from circuitgen.model.parts import PARTS, amplifier
from circuitgen.sim.results import Results
from circuitgen.sim.verification_decks import (FULL_PP_M, POS_LOAD_OHM, STEP_M, STEP_T0, TRI_HZ, TRI_MAX_STEP_S,
                                               TRI_PERIODS, TRI_PP_M, full_triangle)
from circuitgen.verify.checks import VerifyResult

# python-control is imported inside the functions that use it: with scipy.signal and
# matplotlib it takes about a second, which `circuitgen --help`, a build without
# verify and a worker process need not pay
if TYPE_CHECKING:
    import control

__all__ = ["loop_checks", "transient_checks", "triangle_system", "headroom", "pos_monitor_check",
           "closed_loop_figures", "extraction_fault", "REF_TO_D_MAG_DB_MAX",
           "REF_TO_D_PHASE_DEG_MAX", "MODEL_BAND_HZ"]

#: loop.ref_to_d_mag_db's and loop.ref_to_d_phase_deg's limits: how far the
#: ngspice closed loop REF→d may be from the model as built over
#: MODEL_BAND_HZ; beyond them the loop ngspice solved is not the model's (an
#: amplifier or a DRIVE clamp holding the loop at the operating point), and
#: its resonance, damping, bandwidth and ζ are no figures of the loop
REF_TO_D_MAG_DB_MAX = 0.3
REF_TO_D_PHASE_DEG_MAX = 3.0
MODEL_BAND_HZ = 2e4


def headroom(board: BuiltBoard, signals: Mapping[str, NDArray[Any]]) -> tuple[float, str]:
    """Smallest distance (V) of any amplifier output to its swing limit over
    ``signals`` ({reference: volts}, arrays), and which amplifier. The DRIVE
    clamp amplifiers rest at a rail by design (circuitgen.analysis.clamp.rests_at_rail)."""
    d = board.design
    worst, who = math.inf, ""
    for c in board.circuit.components:
        if c.ref not in signals or c.part not in PARTS or rests_at_rail(c):
            continue
        x = signals[c.ref]
        margin = d.board.supply_v - amplifier(c.part_name).swing_v - float(np.max(np.abs(x)))
        if margin < worst:
            worst, who = margin, f"{c.ref} {c.part} ({c.role})"
    return worst, who


#: the POS monitor's divider into the deck's load: R_iso's tolerance (1 %
#: of its 2/3 share) and the follower's closed-loop output resistance leave
#: well under 2 %; R_iso ×10, ÷10, open or shorted move it by 30 % or more
POS_MONITOR_LIMIT_PCT = 2.0


def pos_monitor_check(board: BuiltBoard, sim: Results, res: VerifyResult) -> None:
    """loop.pos_monitor_load_pct: the closed loop was measured with POS into
    POS_LOAD_OHM (its figures above are those of a loaded monitor); POS over
    the monitor's input against the divider of the design's R_iso."""
    if "pos_monitor" not in sim.responses:
        return
    rec = {c["role"]: c for c in board.record["components"]}
    r_iso = rec["mon.riso"].get("value_si") if "mon.riso" in rec else None
    if r_iso is None:
        return
    _f, h = sim.response("pos_monitor")
    expect = POS_LOAD_OHM / (POS_LOAD_OHM + float(r_iso))
    got = float(abs(h[0]))
    res.add("loop.pos_monitor_load_pct", 100 * abs(got / expect - 1), POS_MONITOR_LIMIT_PCT,
            load=POS_LOAD_OHM,
            why=f"{got:.4g} for {expect:.4g} = {POS_LOAD_OHM:g}/({POS_LOAD_OHM:g} + "
                f"{float(r_iso):g}) Ω: the monitor and its isolation resistor as designed; "
                "the loop's figures here are measured with this load on POS")


def loop_checks(board: BuiltBoard, sim: Results, res: VerifyResult) -> None:
    import control
    d = board.design
    add = res.add
    f, h_cl = sim.response("loop_closed")
    _, h_ol = sim.response("loop_open")
    a_b, est = ideal.as_built(board.realized)
    gcl, _ = ideal.closed_loop(d, a_b, **est)
    gol = ideal.plant_displacement(d)
    m = closed_loop_figures(f, h_ol, h_cl, gcl)
    m_sim = {k: m[k] for k in _METRIC_KEYS}
    band_hz = (float(f[0]), float(f[-1]))
    # python-control sampled where ngspice was: the same definitions on the
    # same grid (both normalised at the sweep's lowest frequency)
    w = 2 * np.pi * f
    m_id = response_metrics(control.frd(ideal.response(gol, f), w),
                            control.frd(ideal.response(gcl, f), w), *band_hz)
    res.figures["closed_loop"] = {"ngspice": m_sim, "python_control": m_id}
    add("loop.ref_to_d_mag_db", m["ref_to_d_mag_db"], REF_TO_D_MAG_DB_MAX,
        why="python-control with the α, f_c, g read back; what differs is the op-amps' "
            "finite gain and bandwidth")
    add("loop.ref_to_d_phase_deg", m["ref_to_d_phase_deg"], REF_TO_D_PHASE_DEG_MAX,
        why="as above; the integrator's and buffers' GBW add ≈1° at 20 kHz")
    for key, tol, rel in (("resonance_hz", 1.0, True), ("damping_db", 1.0, False),
                          ("bandwidth_hz", 2.0, True)):
        sv_, iv = m_sim[key], m_id[key]
        err = abs(sv_ / iv - 1) * 100 if rel else abs(sv_ - iv)
        cid = f"loop.{key.rsplit('_', 1)[0]}_error_{'pct' if rel else 'db'}"
        unit = figure(cid).compared_unit
        add(cid, err, tol, reference=iv,
            why=f"ngspice {sv_:.5g} {unit}, python-control {iv:.5g} {unit}")
    add("loop.bandwidth_hz", m_sim["bandwidth_hz"], m_id["bandwidth_hz"])
    pos_monitor_check(board, sim, res)
    z_sim, wn_sim, z_id, wn_id = (m["damping_ratio"], m["wn_rad_s"], m["model_damping_ratio"],
                                  m["model_wn_rad_s"])
    res.figures["damping_ratio"] = {"ngspice_fit": z_sim, "python_control": z_id,
                                    "wn_ngspice_hz": wn_sim / 2 / math.pi,
                                    "wn_python_control_hz": wn_id / 2 / math.pi}
    add("loop.damping_ratio_error", abs(z_sim - z_id), 0.02, reference=z_id,
        why=f"ζ {z_sim:.4f} (ngspice, least-damped pair fitted) vs {z_id:.4f} (poles)")
    poles = control.poles(control.feedback(ideal.loop(d, a_b, **est), 1))
    add("loop.max_pole_real", float(poles.real.max()), 0.0,
        why="stable: every pole in the left half plane")
    # operating point after the start-up from rest (the step deck before its
    # step): no amplifier latched, the stage where REF = 0 puts it
    st = sim.traces["step"]
    i_op = int(np.searchsorted(st.t, STEP_T0)) - 1
    op = {ref: float(v[i_op]) for ref, v in st.signals.items() if ref not in ("d", "ref")}
    worst, who = headroom(board, {ref: np.array([v]) for ref, v in op.items()})
    add("loop.op_headroom_v", worst, figure("loop.op_headroom_v").default_limit,
        t_ms=STEP_T0 * 1e3,
        why=f"tightest: {who}; an amplifier at its rail is latched (inputs swapped, a stage "
            "without feedback)")
    d_op = float(st["d"][i_op])
    res.figures["dc"] = {"displacement_m": d_op, "amplifier_outputs_v": op,
                         "at_s": float(st.t[i_op])}
    add("loop.op_displacement_m", abs(d_op), 0.1 * FULL_PP_M, t_ms=STEP_T0 * 1e3,
        why="the macro-models carry no offsets, so this is the netlist's own imbalance (bridge "
            "arms, stage values); limit 10 % of the range")
    # step: settles, stays, every output inside its swing
    t, x = st.t, st["d"]
    # python-control's step of the model as built, on a uniform grid (the
    # step is a ramp of 1 µs, exact for linear-between-samples input)
    n = 4000
    dt = (t[-1] - STEP_T0) / n
    tu = STEP_T0 + dt * np.arange(-1, n + 1)
    u = np.where(tu > STEP_T0, STEP_M / d.plant.dc_gain_m_per_v, 0.0)
    y = control.forced_response(ideal.balanced(gcl), tu - tu[0], u).outputs
    late = tu > tu[-1] - 5e-3
    x_late = np.interp(tu[late], t, x)
    settle = float(np.max(np.abs(x_late - y[late])) / STEP_M * 100)
    res.figures["step_python_control_final_m"] = float(y[-1])
    add("loop.step_error_pct", settle, 2.0, step_nm=STEP_M * 1e9,
        why="a stable loop follows its model to the end of the run; an unstable one grows "
                 "away from it (AC cannot show it); the run lasts 8/α at least")
    outside = np.abs(x - STEP_M) > 0.02 * STEP_M
    after = t >= STEP_T0
    idx = np.where(outside & after)[0]
    t_settle = float(t[idx[-1]] - STEP_T0) if len(idx) else 0.0
    res.figures["step"] = {"overshoot_pct": float((x.max() / STEP_M - 1) * 100),
                           "settling_s": t_settle}
    hw, who = headroom(board, st.signals)
    add("loop.step_headroom_v", hw, 0.5,
        why=f"tightest: {who}; a stage with positive feedback runs to a rail when disturbed")


#: the keys of response_metrics (verify.json's closed_loop.ngspice)
_METRIC_KEYS = ("resonance_hz", "open_loop_peak_db", "closed_loop_at_resonance_db",
                "closed_loop_peak_db", "damping_db", "damping_at_resonance_db", "bandwidth_hz")


def closed_loop_figures(f: NDArray[np.float64], h_ol: NDArray[np.complex128],
                        h_cl: NDArray[np.complex128], gcl: Any) -> dict[str, float]:
    """verify's closed-loop figures of an ngspice sweep ``f`` (Hz): the
    plant's DRIVE→d ``h_ol`` and the loop's REF→d ``h_cl``, against the model
    as built ``gcl`` (python-control): resonance, damping and −3 dB
    bandwidth (:func:`circuitgen.analysis.response.response_metrics`), ζ and
    ω_n of the least-damped pair fitted to ngspice with the model's own
    (:func:`circuitgen.analysis.response.dominant_fit`), and how far ngspice's
    REF→d is from the model up to MODEL_BAND_HZ (dB, °). The one
    extraction of these figures: verify's loop checks and every Monte Carlo
    run read them here (:func:`extraction_fault` says when they are none)."""
    import control
    w = 2 * np.pi * f
    out = dict(response_metrics(control.frd(h_ol, w), control.frd(h_cl, w), float(f[0]),
                                float(f[-1])))
    i_cl = ideal.response(gcl, f)
    band = f <= MODEL_BAND_HZ
    out["ref_to_d_mag_db"] = float(np.max(np.abs(ideal.db(h_cl[band] / i_cl[band]))))
    out["ref_to_d_phase_deg"] = float(np.max(np.abs(np.angle(h_cl[band] / i_cl[band],
                                                             deg=True))))
    try:
        z, wn, z0, wn0 = dominant_fit(f, h_cl, gcl)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        z = wn = z0 = wn0 = math.nan
    out.update(damping_ratio=z, wn_rad_s=wn, model_damping_ratio=z0, model_wn_rad_s=wn0)
    return out


def extraction_fault(m: Mapping[str, float]) -> str | None:
    """Why the figures of :func:`closed_loop_figures` ``m`` are no figures of
    the loop, or None when they are: a figure that is not finite, or an
    ngspice REF→d beyond loop.ref_to_d_mag_db's or loop.ref_to_d_phase_deg's
    limit from the model as built (the loop ngspice solved is another
    one)."""
    bad = [k for k in ("bandwidth_hz", "damping_db", "damping_ratio") if not math.isfinite(m[k])]
    if bad:
        return f"{', '.join(bad)} could not be computed from the ngspice response"
    mag, ph = m["ref_to_d_mag_db"], m["ref_to_d_phase_deg"]
    if not (mag <= REF_TO_D_MAG_DB_MAX and ph <= REF_TO_D_PHASE_DEG_MAX):
        return (f"ngspice's REF→d is {mag:.3g} dB / {ph:.3g}° from the model as built up to "
                f"{MODEL_BAND_HZ:g} Hz (verify's limits {REF_TO_D_MAG_DB_MAX:g} dB, "
                f"{REF_TO_D_PHASE_DEG_MAX:g}°): the loop at this operating point is not the "
                "model's")
    return None


def triangle_system(board: BuiltBoard, closed: bool) -> tuple[control.TransferFunction, float]:
    """The ideal system of the triangle test and its lag at 130 Hz (s)."""
    d = board.design
    a_b, est = ideal.as_built(board.realized)
    sysd = ideal.closed_loop(d, a_b, **est)[0] if closed else ideal.plant_displacement(d)
    lag = -float(np.angle(ideal.response(sysd, [TRI_HZ])[0])) / (2 * np.pi * TRI_HZ)
    return sysd, lag


def transient_checks(board: BuiltBoard, sim: Results, res: VerifyResult) -> None:
    import control
    d = board.design
    add = res.add
    per = 1 / TRI_HZ
    amp = TRI_PP_M / 2 / d.plant.dc_gain_m_per_v
    out = {}
    for closed in (False, True):
        tag = "closed" if closed else "open"
        # python-control takes the input as linear between samples, so the
        # triangle is exact on any grid with its corners on samples
        n_per = TRI_PERIODS[f"triangle_{tag}"]
        tt = np.linspace(0, n_per * per, int(round(2000 * n_per)) + 1)
        tr = sim.traces[f"triangle_{tag}"]
        sysd, lag = triangle_system(board, closed)
        pp, rms = deviation(tr.t, tr["d"], per, lag)
        y = control.forced_response(ideal.balanced(sysd), tt, tri_wave(tt, amp, TRI_HZ)).outputs
        ppi, rmsi = deviation(tt, y, per, lag)
        out[tag] = {"pp_m": pp, "rms_m": rms, "python_control_pp_m": ppi,
                    "python_control_rms_m": rmsi, "lag_s": lag}
        add(f"transient.triangle_{tag}_error_pct", abs(pp / ppi - 1) * 100, 5.0, reference=ppi,
            why=f"ngspice {pp * 1e9:.3g} nm, python-control {ppi * 1e9:.3g} nm; the stimulus is "
                f"the same; time steps differ (ngspice ≤ {TRI_MAX_STEP_S['triangle_' + tag] * 1e6:g} µs, "
                "python-control 3.8 µs, exact for a piecewise-linear input)")
    res.figures["triangle_130hz_600nm"] = out
    hw, who = headroom(board, sim.traces["triangle_full"].signals)
    add("transient.full_range_headroom_v", hw, 0.0, pp_um=full_triangle(d)[0] * 1e6,
        why=f"tightest: {who}; no output (integrator included) may reach its swing limit")
