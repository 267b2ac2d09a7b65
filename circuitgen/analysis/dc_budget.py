"""DC budget of the strain channel: the untrimmed offset at the displacement,
the bridge-zero trim (range and resolution), the zero drift per kelvin, the
scale drift and the worst-case mismatch of the two paths' sensitivities.

Everything is referred to the displacement d the loop settles at: the loop
servoes the blended sensor reading to REF, and at DC the blend is the strain
path alone (F_L(0) = 1, F_H(0) = 0), so an offset anywhere in the strain path
moves the stage by that offset over the path's sensitivity. Nothing downstream
removes it; the trim at the bridge does, once, and the drift is what is left.

Conversions (S_b = S_s/A_v, the bridge sensitivity, V/m, A_v = strain.amp_gain):

* a voltage at the in-amp input (SGP − SGN): d = V/S_b (the paper's figures:
  1 µV ≈ 5.5 nm);
* a voltage at the in-amp output (SG): d = V/(G1·k_load·S_b);
* a voltage at POS: d = V·G_dV(0) (POS is 1 V per plant.dc_gain_m_per_v).

Half bridge (FACTS.md): gauges SGP–0 and SGEXC–SGN, completion resistors
SGEXC–SGP and SGN–0; errors δ_a, δ_b of two resistors in opposite arms give
V(SGP) − V(SGN) ≈ −V_b(δ_a + δ_b)/4: tolerances and common drift ADD.

The trim: a trimmer R_p across the excitation (trim.upper SGEXC–wiper,
trim.lower wiper–0, setting x = R_lower/R_p, the wiper at x·V_b) feeds SGP
through R_bal. Against the bridge's 175 Ω at SGP it moves V(SGP) by
(x·V_b − V_b/2)·R_s/(R_s + R_bal + x(1−x)R_p): ratiometric (every term scales
with V_b) and zero at mid-travel.
"""

import functools
import math

from circuitgen.core.errors import ParameterError
from circuitgen.emit.models import KT4
from circuitgen.model.parts import PARTS, dc, PASSIVES

__all__ = ["first_stage_gain", "design_offset_v", "balance_resistor", "trim_shift_v",
           "trim_setting", "load_factor", "dc_budget", "TRIM_MARGIN", "TRIM_OHM",
           "RANGE_M", "G1_MAX", "MISMATCH_LIMIT_PCT", "DRIFT_LIMIT_M_PER_K",
           "RESOLUTION_LIMIT_M", "SWING_MARGIN"]

#: The trim range covers the worst-case untrimmed offset by this factor.
TRIM_MARGIN = 1.2
#: The trimmer across the excitation (Bourns 3296W-1-103LF): 0.5 mA from SGEXC.
TRIM_OHM = 10e3
#: Largest first-stage gain: RG ≥ 10 Ω with the AD8429's 6 kΩ (issue 9).
G1_MAX = 601.0
#: Untrimmed, the in-amp output uses at most this fraction of its swing.
SWING_MARGIN = 0.5
#: The stage's range (§2: 10 µm lateral range), for the scale drift.
RANGE_M = 10e-6
#: Zero drift of the board at the displacement, at most (issue 9).
DRIFT_LIMIT_M_PER_K = 5e-9
#: Trim resolution, at most: 0.2 % of the 10 µm range.
RESOLUTION_LIMIT_M = 20e-9
#: Paths' sensitivity mismatch, at most: a step of ε between F_L and F_H
#: makes |F_L(1+ε) + F_H| move by 20·log10(1 + ε) dB across f_c; 0.05 dB
#: (the flatness promised by stages.flatness_db) is ε = 0.577 %.
MISMATCH_LIMIT_PCT = 100 * (10 ** (0.05 / 20) - 1)

R_BAL_MIN = 1e3
#: In-amps in parallel on the bridge (synth.INA_ROLES): their bias and offset
#: currents all flow in the bridge's 175 Ω; their offset voltages average.
INA_COUNT = 2


def _bridge_half_ohm(d):
    return d.strain.gauge_ohm / 2


def _bridge_sens(d):
    """S_b, the bridge's V/m at the in-amp input."""
    return d.strain.sensitivity_v_per_m / d.strain.amp_gain


def _bridge_imbalance_v(d):
    """Worst-case |V(SGP) − V(SGN)| from the gauges' and the completion
    resistors' tolerances: V_b(2 t_g + 2 t_c)/4."""
    vb = d.strain.excitation_v
    return {"gauges": vb * 2 * d.strain.gauge_tolerance / 4,
            "completion resistors": vb * 2 * d.tolerances.bridge_completion / 4}


def design_offset_v(d):
    """Worst-case untrimmed offset at the in-amp input (V) from the design and
    the part data alone (the bridge, VOSI and I_os·R_s): what sets G1 and R_bal."""
    ina = d.parts.bridge_amp
    return (sum(_bridge_imbalance_v(d).values()) + dc(ina, "vos_in_v")
            + INA_COUNT * dc(ina, "ios_a") * _bridge_half_ohm(d))


@functools.lru_cache(maxsize=64)
def first_stage_gain(d):
    """G1 of the in-amp: at most G1_MAX and the total gain, and low enough that
    the untrimmed worst case (× G1, + VOSO) stays within SWING_MARGIN of the
    output swing, so the technician can read SG while trimming. G1 is
    1 + K/RG with RG a value of the design's series from K/(G1 − 1) (and at
    least 10 Ω) up to three times that, chosen so that the g_L and g_H stages'
    E-series realizations match (the paths' gain mismatch)."""
    from circuitgen.core.series import values
    p = PARTS[d.parts.bridge_amp]
    swing = d.board.supply_v - p.swing_v
    g_fit = (SWING_MARGIN * swing - dc(p.name, "vos_out_v")) / design_offset_v(d)
    g = min(G1_MAX, d.strain.amp_gain, g_fit)
    if g <= 1.5:
        raise ParameterError("strain.gauge_tolerance", f"{d.strain.gauge_tolerance:g}",
                             f"the untrimmed bridge offset ({1e3 * design_offset_v(d):.3g} mV) "
                             "leaves the in-amp no gain within its swing")
    rg_ideal = p.gain_k_ohm / (g - 1)
    cands = [v for v in values(d.board.resistor_series, rg_ideal * (1 - 1e-9), rg_ideal * 3.0)
             if v >= 10.0 * (1 - 1e-9)]
    # of the RG values from the ideal up to three times it (G1 down to about a
    # third: a ratio of two E96 values is only within ±1.2 % of a request, so
    # an inverting g_H stage may need the wider search),
    # the smallest (least noise) with which the g_L stage's E-series ratio
    # matches the g_H stage's own realization within 0.01 % (the paths'
    # mismatch); failing that, the best match
    from circuitgen.synth.channel import AVG_SOURCE_OHM, scaler_realized
    series = d.board.resistor_series
    k_load = load_factor(d.strain.gauge_ohm, balance_resistor(d, series), TRIM_OHM)
    gh_err = math.log(scaler_realized(d.g_h, series) / d.g_h) if 0.01 <= abs(d.g_h) <= 100 else 0.0

    def err(rg):
        want = d.g_l * d.strain.amp_gain / ((1 + p.gain_k_ohm / rg) * k_load)
        if not 0.01 <= abs(want) <= 100:
            return math.inf
        return abs(math.log(scaler_realized(want, series, AVG_SOURCE_OHM) / want) - gh_err)
    errs = [(err(v), v) for v in cands]
    good = [v for e, v in errs if e <= 1e-4]
    rg = min(good) if good else min(errs)[1]
    return 1 + p.gain_k_ohm / rg


@functools.lru_cache(maxsize=64)
def balance_resistor(d, series):
    """R_bal for a trim range of TRIM_MARGIN × the untrimmed worst case: the
    largest series value with (V_b/2)·R_s/(R_s + R_bal) ≥ that range."""
    from circuitgen.core.series import values
    need = TRIM_MARGIN * design_offset_v(d)
    rs = _bridge_half_ohm(d)
    r_ideal = rs * (d.strain.excitation_v / 2 / need - 1)
    if r_ideal < R_BAL_MIN:
        cover = d.strain.excitation_v / 2 * rs / (rs + R_BAL_MIN)
        raise ParameterError("strain.gauge_tolerance", f"{d.strain.gauge_tolerance:g}",
                             f"the untrimmed bridge offset ({1e3 * need / TRIM_MARGIN:.3g} mV "
                             f"worst case) is beyond the bridge trim (R_bal ≥ 1 kΩ covers "
                             f"{1e3 * cover / TRIM_MARGIN:.3g} mV with a {TRIM_MARGIN:g}× margin); "
                             "accepted: gauges whose worst-case imbalance the trim covers")
    return max(v for v in values(series, R_BAL_MIN, r_ideal * 1.0001) if v <= r_ideal * 1.0001)


def load_factor(gauge_ohm, r_bal, r_trim, x=0.5):
    """k_load: the bridge's differential signal at the in-amp input over its
    open-circuit value, with R_bal + the wiper's resistance loading SGP (one
    half of the signal divided by R_s/(R_s + R_load))."""
    rs = gauge_ohm / 2
    r_load = r_bal + x * (1 - x) * r_trim
    return (1 + r_load / (r_load + rs)) / 2


def _trim_parts(ckt):
    up, lo, rb = (ckt.by_role(r).value for r in ("trim.upper", "trim.lower", "trim.rbal"))
    return up, lo, rb


def trim_shift_v(d, r_upper, r_lower, r_bal, vb=None):
    """The shift of V(SGP) (≈ of V(SGP) − V(SGN)) the trim gives at a setting,
    against the wiper at mid-travel (exact Thevenin arithmetic, the bridge
    balanced otherwise)."""
    vb = d.strain.excitation_v if vb is None else vb
    rs = _bridge_half_ohm(d)
    rp = r_upper + r_lower
    x = r_lower / rp
    r_load = r_bal + r_upper * r_lower / rp
    return (x * vb - vb / 2) * rs / (rs + r_load)


def trim_setting(d, ckt, v_p0, v_n, r_s=None):
    """The setting x (trim.lower/R_p) that nulls V(SGP) − V(SGN), for the
    bridge's open-circuit node voltages ``v_p0`` (SGP, without the trim) and
    ``v_n`` (SGN) and SGP's source resistance ``r_s`` (default the two arms'
    nominal 175 Ω): V(SGP) = v_p0 + (x·V_b − v_p0)·r_s/(r_s + R_bal + x(1−x)R_p),
    solved for V(SGP) = v_n by bisection."""
    up, lo, rb = _trim_parts(ckt)
    rp = up + lo
    vb = d.strain.excitation_v
    r_s = _bridge_half_ohm(d) if r_s is None else r_s

    def f(x):
        return v_p0 + (x * vb - v_p0) * r_s / (r_s + rb + x * (1 - x) * rp) - v_n
    a, b = 0.0, 1.0
    if f(a) * f(b) > 0:
        raise ValueError(f"V(SGP) − V(SGN) = {v_p0 - v_n:g} V is outside the trim range")
    for _ in range(80):
        m = (a + b) / 2
        if f(a) * f(m) <= 0:
            b = m
        else:
            a = m
    return (a + b) / 2


def _stage_offset_gain(ckt, prefix):
    """Noise gain (1 + Rf/Rg or 1 + Rf/Rin) of a scaler stage: how its op-amp's
    offset reaches the stage output."""
    from circuitgen.synth.channel import stage_resistors
    roles = stage_resistors(ckt, prefix)
    if "rf" in roles and "rg" in roles:
        return 1 + roles["rf"] / roles["rg"]
    if "rf" in roles and "rin" in roles:
        return 1 + roles["rf"] / roles["rin"]
    return 1.0


def _sum_abs(terms):
    return sum(abs(v) for v in terms.values())


def dc_budget(d, ckt, realized, alpha=None):
    """The DC budget of a circuit (read back or synthesized): a dict of figures
    (SI), each term itemised, for verify.json's ``figures.dc_budget`` and
    design.json's ``dc_budget``."""
    from circuitgen.synth.channel import bridge_amps, difference_gains, scaler_gain
    ina = ckt.by_role("ina.amp").part
    n_ina = len(bridge_amps(ckt)[0])                  # their currents add in the bridge
    op = ckt.by_role("gain_l.amp").part
    vb = d.strain.excitation_v
    rs = _bridge_half_ohm(d)
    s_b = abs(_bridge_sens(d))                          # figures are magnitudes
    g1 = realized["bridge_gain"]["realized"]
    up, lo, rb = _trim_parts(ckt)
    rp = up + lo
    k_load = load_factor(d.strain.gauge_ohm, rb, rp, lo / rp)
    g_stage = scaler_gain(ckt, "gain_l")
    to_m_in = 1 / s_b                                  # V at the in-amp input -> m
    to_m_sg = 1 / abs(g1 * k_load * s_b)               # V at SG -> m
    to_m_pos = d.plant.dc_gain_m_per_v                 # V at POS -> m
    # ---- untrimmed offset -------------------------------------------------
    imb = _bridge_imbalance_v(d)
    r_sgp = 1 / (1 / rs + 1 / (rb + rp / 4))           # source resistance at SGP, wiper mid
    vos_op = dc(op, "vos_v")
    k_ref, k_pos = difference_gains(ckt)
    off = {
        "gauges (off board, ±{:g} %)".format(100 * d.strain.gauge_tolerance): imb["gauges"] * to_m_in,
        "completion resistors (±{:g} %)".format(100 * d.tolerances.bridge_completion):
            imb["completion resistors"] * to_m_in,
        # the average of the in-amps' offsets is at most the worst of them
        "in-amp input offset VOSI (their average)": dc(ina, "vos_in_v") * to_m_in,
        "in-amp output offset VOSO / G1 (their average)": dc(ina, "vos_out_v") * to_m_sg,
        f"in-amp offset current × R_s ({n_ina} in-amps)": n_ina * dc(ina, "ios_a") * rs * to_m_in,
        f"in-amp bias current × source mismatch (R_bal; {n_ina} in-amps)":
            n_ina * dc(ina, "ib_a") * (rs - r_sgp) * to_m_in,
        "g_L stage offset": vos_op * _stage_offset_gain(ckt, "gain_l") / g_stage * to_m_sg,
        "POS buffer, difference amplifier, integrator offsets":
            vos_op * (1 + (1 + k_ref) + 1) / k_pos * to_m_pos,
        "reference tolerance × bridge imbalance":
            dc(d.parts.reference, "accuracy") * sum(imb.values()) * to_m_in,
        "excitation buffer offset × bridge imbalance":
            dc(op, "vos_v") / vb * sum(imb.values()) * to_m_in,
    }
    untrimmed = _sum_abs(off)
    untrimmed_in_v = untrimmed / to_m_in
    # ---- trim ---------------------------------------------------------------
    shift_hi = trim_shift_v(d, 0.0, rp, rb)            # wiper at SGEXC
    shift_lo = trim_shift_v(d, rp, 0.0, rb)            # wiper at 0
    trim_range_v = min(abs(shift_hi), abs(shift_lo))
    adj = PASSIVES["3296W"]["adjustability"][0]
    res_v = adj * vb * rs / (rs + rb)                  # one setting step, at the ends (steepest)
    # ---- zero drift (per kelvin) --------------------------------------------
    tcr_foil = dc("Z-foil", "tcr_per_k")
    tcr_pot = dc("3296W", "tcr_per_k")
    v_trim = untrimmed_in_v                            # the trim's injection, worst case
    r_load = rb + rp / 4
    nonratio_v = (dc(ina, "vos_in_v") + n_ina * dc(ina, "ios_a") * rs
                  + dc(ina, "vos_out_v") / g1)         # offsets the ratiometric trim cancels at V_b
    drift = {
        "completion resistors TCR (both ADD, one thermal island)":
            vb * 2 * tcr_foil / 4 * to_m_in,
        "trim: R_bal TCR (Z-foil) × injection": v_trim * tcr_foil * rb / (rs + r_load) * to_m_in,
        "trim: trimmer TCR × wiper resistance × injection":
            v_trim * tcr_pot * (rp / 4) / (rs + r_load) * to_m_in,
        "in-amp input offset drift": dc(ina, "vos_in_drift_v_per_k") * to_m_in,
        "in-amp output offset drift / G1": dc(ina, "vos_out_drift_v_per_k") * to_m_sg,
        f"in-amp offset-current drift × R_s ({n_ina} in-amps)":
            n_ina * dc(ina, "ios_drift_a_per_k") * rs * to_m_in,
        "g_L stage offset drift": dc(op, "vos_drift_v_per_k") * _stage_offset_gain(ckt, "gain_l")
            / g_stage * to_m_sg,
        "POS buffer, difference amplifier, integrator offset drift":
            dc(op, "vos_drift_v_per_k") * (1 + (1 + k_ref) + 1) / k_pos * to_m_pos,
        "reference drift × the non-ratiometric offsets it no longer matches":
            dc(d.parts.reference, "tempco_per_k") * nonratio_v * to_m_in,
    }
    # ---- scale drift (ppm/K of the strain path's sensitivity) ---------------
    tf = dc("thin_film_0p1pct", "tcr_per_k")
    frac_l = 1 - 1 / _stage_offset_gain(ckt, "gain_l") if abs(g_stage) != 1 else 0.0
    scale = {
        "RG TCR": tf * (g1 - 1) / g1,
        "in-amp gain drift": dc(ina, "gain_drift_per_k"),
        "g_L resistors' TCR (ratio, untracked)": 2 * tf * frac_l,
        "reference tempco (bridge sensitivity ∝ V_b)": dc(d.parts.reference, "tempco_per_k"),
    }
    scale_total = _sum_abs(scale)
    drift[f"scale drift × the {RANGE_M * 1e6:g} µm range"] = scale_total * RANGE_M
    drift_total = _sum_abs(drift)
    wide = drift_total + vb * 2 * (dc("Z-foil", "tcr_wide_per_k") - tcr_foil) / 4 * to_m_in
    p_dummy = (vb / 2) ** 2 / d.strain.gauge_ohm
    dt_self = p_dummy * PASSIVES["Z-foil"]["theta_k_per_w"][0]
    warmup = vb * 2 * tcr_foil * dt_self / 4 * to_m_in
    # ---- gain mismatch of the two paths -----------------------------------
    from circuitgen.verify.netlist import path_mismatch, path_refs, worst_case
    res_part = worst_case(lambda c: path_mismatch(d, c, alpha), ckt, path_refs(ckt))
    mism = {
        "both RG (0.1 %), g_L, g_H resistors at their tolerance corners (with the E-series realization)":
            100 * res_part,
        "in-amp gain error": 100 * dc(ina, "gain_error"),
        "reference initial accuracy (bridge sensitivity ∝ V_b)":
            100 * dc(d.parts.reference, "accuracy"),
        "excitation buffer offset": 100 * dc(op, "vos_v") / vb,
    }
    mism_total = _sum_abs(mism)
    return {
        "untrimmed_offset_m": untrimmed,
        "untrimmed_offset_at_ina_input_v": untrimmed_in_v,
        "untrimmed_ina_output_v": untrimmed_in_v * g1 + dc(ina, "vos_out_v"),
        "ina_swing_v": d.board.supply_v - PARTS[ina].swing_v,
        "untrimmed_terms_m": off,
        "first_stage_gain": g1,
        "load_factor": k_load,
        "trim_range_m": trim_range_v * to_m_in,
        "trim_range_v": trim_range_v,
        "trim_range_ends_v": [shift_lo, shift_hi],
        "trim_margin": trim_range_v / untrimmed_in_v,
        "trim_resolution_m": res_v * to_m_in,
        "trim_resolution_v": res_v,
        "trim_turns_full_range": PASSIVES["3296W"]["turns"][0],
        "trim_m_per_turn": 2 * trim_range_v * to_m_in / PASSIVES["3296W"]["turns"][0],
        "drift_m_per_k": drift_total,
        "drift_terms_m_per_k": drift,
        "drift_m_per_k_wide_range": wide,
        "drift_note": "worst-case sum of the terms' magnitudes over the board's 0…60 °C; with "
                      "the completion resistors' −55…125 °C TCR: drift_m_per_k_wide_range",
        "warmup_m": warmup,
        "warmup_note": f"self-heating of each completion resistor: {p_dummy * 1e3:.3g} mW × "
                       f"{PASSIVES['Z-foil']['theta_k_per_w'][0]:g} K/W = {dt_self:.2g} K, "
                       "both in the direction that adds",
        "scale_drift_ppm_per_k": 1e6 * scale_total,
        "scale_terms_ppm_per_k": {k: 1e6 * v for k, v in scale.items()},
        "scale_drift_m_per_k_at_range": scale_total * RANGE_M,
        "gain_mismatch_pct": mism_total,
        "gain_mismatch_terms_pct": mism,
        "limits": {"drift_m_per_k": DRIFT_LIMIT_M_PER_K, "trim_resolution_m": RESOLUTION_LIMIT_M,
                   "gain_mismatch_pct": MISMATCH_LIMIT_PCT, "trim_margin": TRIM_MARGIN},
        "ratiometric": "cancel with the excitation: the bridge, the trim (its wiper divides "
                       "SGEXC) and the excitation buffer's offset at the null; the reference's "
                       "tolerance and drift remain only as scale (gain mismatch, scale drift) and "
                       "on the non-ratiometric offsets the trim nulled",
        "rg_noise_v_per_rthz": math.sqrt(KT4 * ckt.by_role("ina.rg").value),
    }
