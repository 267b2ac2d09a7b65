"""The DRIVE isolation resistor and the DRIVE clamp with anti-windup, as
values (issue 9, points 3 and 4): how the clamp works, its thresholds and
its loop are :mod:`circuitgen.analysis.clamp`.
"""

from __future__ import annotations

import math

from circuitgen.analysis.clamp import (MARGIN_FRACTION, VF_MAX_V, VREF_TOL, drive_range,
                                       i_err_max, vref_v)
from circuitgen.core.errors import ParameterError
from circuitgen.core.series import nearest, ratio_pair, values
from circuitgen.model.design import Design
from circuitgen.model.parts import OpAmp, part

__all__ = ["R_ISO", "RHO", "R_S_MIN", "design_r_iso", "design_clamp"]

#: DRIVE isolation resistor (nearest value of the design's series is used):
#: with the 1 nF cable its pole-zero pair sits at 1/(2π(R_iso + R_out)C) …
#: 1/(2π R_iso C) ≈ 2.7 … 3.2 MHz, below the op-amp's 10 MHz crossover, so the
#: cable costs a few degrees of phase margin instead of the pole of the
#: op-amp's output resistance alone
R_ISO = 49.9


def design_r_iso(d: Design) -> float:
    """The isolation resistor the design places: R_ISO's nearest value of its
    resistor series."""
    return nearest(R_ISO, d.board.resistor_series, 10.0, 1e3)


#: series resistor of each clamp over the integrator resistor. With the
#: resting diodes (module text) R_s also carries the resting current
#: (|out| − V_F)/R_s of an amplifier at its rail, so it is not the ≈ 0.05
#: that makes the clamp error (V_F + I_max·R_s)/G smallest (G ∝ √ρ at the
#: stability bound): 0.5 keeps the resting current ≈ 1.5 mA at R_i = 20 kΩ
#: and leaves V_F + I_max·R_s ≈ 8.5 V inside the amplifier's swing
RHO = 0.5
#: smallest R_s: the resting current's dissipation (V_s − swing)²/R_s at most
#: 22 mW (a fifth of a 0.1 W 0603 thin-film part)
R_S_MIN = 10e3
#: clamp crossover at most this fraction of the clamp amplifier's bandwidth
_X_FRACTION = 0.25
_G_MIN, _G_MAX = 1.5, 100.0
_R = (10e3, 1e6)          # vref and drv_o see at most ≈ 0.5 mA


def _gain_for(alpha: float, rho: float, gbw_hz: float, noise_per_gain: float,
              offset: float) -> float:
    """Largest clamp gain G with G·G' ≤ ρ·ω_GBW·_X_FRACTION/α, G' = offset +
    noise_per_gain·G (the clamp amplifier's noise gain)."""
    x = rho * 2 * math.pi * gbw_hz * _X_FRACTION / alpha
    a, b = noise_per_gain, offset
    g = (-b + math.sqrt(b * b + 4 * a * x)) / (2 * a)
    return min(_G_MAX, max(_G_MIN, g))


def design_clamp(d: Design, ri: float, ci: float) -> dict[str, float]:
    """Resistor values {role: ohms} of the two clamps for an integrator R_i,
    C_i: thresholds set so that the worst-case clamp level at full overdrive
    lies MARGIN_FRACTION of the span inside the DRIVE range."""
    rs_name = d.board.resistor_series
    tm = d.tolerances.matched_resistor
    tr = d.tolerances.resistor
    op = part("opamp", d.parts.opamp)
    assert isinstance(op, OpAmp)
    vref = vref_v(d)
    lo, hi = drive_range(d)
    span = hi - lo
    alpha = 1 / (ri * ci)
    i_max = i_err_max(d, ri, tr)
    # R_s: RHO·R_i, at least R_S_MIN, and small enough that the amplifier can
    # still push the largest ERR current through it and a diode
    r_cap = (d.board.supply_v - op.swing_v - VF_MAX_V) / (i_max * (1 + tr))
    r_s = nearest(min(max(RHO * ri, R_S_MIN), r_cap), rs_name, 10.0, 1e6)
    if r_s > r_cap:
        r_s = max(v for v in values(rs_name, 10.0, r_cap))
    rho = r_s / ri
    out = {"clamp_hi.rs": r_s, "clamp_lo.rs": r_s}
    # threshold tolerance: V_ref and four 0.1 % resistors (each of sensitivity ≤ 1)
    t_tol = VREF_TOL + 4 * tm
    # upper clamp: G' = 1 + k = 1 + G·D_th/V_ref
    g_h = _gain_for(alpha, rho, op.gbw_hz, hi / vref, 1.0)
    over_h = (VF_MAX_V + i_max * r_s * (1 + tr)) / g_h
    th_h = (hi - MARGIN_FRACTION * span - over_h) / (1 + t_tol)
    # lower clamp: G' = G(1 + |D_th|/V_ref)
    g_l = _gain_for(alpha, rho, op.gbw_hz, 1 + abs(lo) / vref, 0.0)
    over_l = (VF_MAX_V + i_max * r_s * (1 + tr)) / g_l
    th_l = (lo + MARGIN_FRACTION * span + over_l) / (1 + t_tol)
    if not th_l < 0 < th_h or th_h - th_l < 0.5 * span:
        raise ParameterError(
            "alpha", f"{alpha:.4g} 1/s",
            f"the DRIVE clamp cannot be made stable at this integrator gain inside "
            f"[{lo:g}, {hi:g}] V (clamp gains {g_l:.2g}, {g_h:.2g} leave "
            f"{th_l:.3g} … {th_h:.3g} V); widen plant.hv_output_min_v/max_v or lower α")
    k = g_h * th_h / vref
    r4, r3 = ratio_pair(k, rs_name, *_R)
    k = r4 / r3
    beta = k * vref / ((1 + k) * th_h)            # R2/(R1 + R2) for that threshold
    if not beta < 1:
        raise ParameterError("plant.hv_output_max_v", d.plant.hv_output_max_v,
                             f"gives a DRIVE clamp threshold of {th_h:.3g} V, too close to the "
                             f"{vref:g} V reference for the upper clamp's divider; accepted "
                             f"from about {1.5 * vref * d.plant.hv_gain:g} V")
    r1, r2 = ratio_pair(1 / beta - 1, rs_name, *_R)
    out.update({"clamp_hi.r1": r1, "clamp_hi.r2": r2, "clamp_hi.r3": r3, "clamp_hi.r4": r4})
    q = abs(th_l) / vref                          # R1/R2
    r1, r2 = ratio_pair(q, rs_name, *_R)
    gp = g_l * (1 + r1 / r2)
    r4, r3 = ratio_pair(gp - 1, rs_name, *_R)
    out.update({"clamp_lo.r1": r1, "clamp_lo.r2": r2, "clamp_lo.r3": r3, "clamp_lo.r4": r4})
    return out


