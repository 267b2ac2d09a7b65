"""Actuator and amplifier limits (issue 9, point 3) and the DRIVE isolation
resistor (point 4).

The HV amplifier may see at its input only DRIVE ∈ [D_lo, D_hi] =
[hv_output_min_v, hv_output_max_v] / hv_gain (:func:`drive_range`); verify
checks every closed-loop transient against it (verify/limits.py). The
integrator's op-amp drives the cable through R_iso with its feedback taken
before the resistor, so into the HV amplifier's input resistance R_in the
DC gain is R_in/(R_in + R_iso) (:func:`iso_gain`), folded into the realized α.

The DRIVE clamp with anti-windup: two clamp amplifiers watch the
integrator's op-amp output ``drv_o`` and, each through R_s and one diode of
its own BAV199 pair into the integrator's summing node ``int_n``, cancel
the ERR current when ``drv_o`` reaches a threshold, so the integrator
itself stops (no windup):

* upper clamp, a difference amplifier: out_h = (1 + R4/R3)·R2/(R1 + R2)·drv_o
  − (R4/R3)·V_ref, zero at D_th,h = (R4/R3)·V_ref / ((1 + R4/R3)·R2/(R1 + R2));
  above it out_h drives current through R_s into ``clh_x`` and the pair's
  D2 (CA → K) into int_n;
* lower clamp, + input a divider between drv_o and V_ref: out_l =
  (1 + R4/R3)·(R2·drv_o + R1·V_ref)/(R1 + R2), zero at D_th,l = −V_ref·R1/R2;
  below it out_l pulls current out of int_n through D1 (A → CA) into
  ``cll_x`` and R_s.

Each pair's other diode holds its node ``clh_x``/``cll_x`` one forward drop
beyond ground while the clamp rests (D1 from ground into clh_x, D2 from
cll_x to ground): the diode at int_n then sits at a fixed reverse bias of
V_F, so its junction capacitance goes from the virtual ground to a fixed
voltage and α stays 1/(R_i·C_i)·(iso term), whether the clamp amplifier is
at its rail or still linear (its output moves only the resting current
(|out| − V_F)/R_s, and V_F by n·V_T·ln of it).

With gain G = ∂out/∂drv_o, the clamp holds drv_o at D_th ± (V_F + I·R_s)/G
for an ERR current I ≤ I_max = (V_s − swing)/R_i. The clamp loop is G/(s C_i
(R_s + r_d)) times the clamp amplifier's closed-loop pole GBW/G' (G' its
noise gain): crossover ω_x ≤ G/(R_s C_i), kept at most 1/4 of GBW/G' for
every α, which sets G (docs/stages.md, "Limits").
"""

import math

from circuitgen.core.errors import ParameterError
from circuitgen.model.parts import part
from circuitgen.core.series import nearest, ratio_pair, values

__all__ = ["R_ISO", "R_ISO_MIN", "CABLE_F", "RHO", "VF_MAX_V", "VREF_TOL", "MARGIN_FRACTION",
           "R_S_MIN", "DIODE_ROLES", "rests_at_rail", "drive_range", "design_r_iso", "design_clamp", "clamp_figures",
           "iso_gain"]

#: DRIVE isolation resistor (nearest value of the design's series is used):
#: with the 1 nF cable its pole-zero pair sits at 1/(2π(R_iso + R_out)C) …
#: 1/(2π R_iso C) ≈ 2.7 … 3.2 MHz, below the op-amp's 10 MHz crossover, so the
#: cable costs a few degrees of phase margin instead of the pole of the
#: op-amp's output resistance alone
R_ISO = 49.9
#: the cable capacitance the board must drive (issue 9)
CABLE_F = 1e-9
#: Smallest isolation resistor that keeps the OPA192 stable into the cable,
#: Ω: TI's OPAx192 "small-signal overshoot vs capacitive load" curves, as
#: read in a secondary source (f4inx.github.io, "On stability of capacitive
#: loaded op-amps", 2025: with 25 Ω the overshoot stays under 25 % at any
#: load; about 40 % at 1 nF without). Not confirmed from the data sheet
#: itself. A rule on the value, not a simulation: the single-pole macro-model
#: (models.py) has no second pole for the load to push into instability, so
#: no ngspice deck here can show it.
R_ISO_MIN = 25.0


def drive_range(d):
    """(D_lo, D_hi): the HV amplifier's input range that keeps its output in
    [hv_output_min_v, hv_output_max_v]."""
    p = d.plant
    return p.hv_output_min_v / p.hv_gain, p.hv_output_max_v / p.hv_gain


def design_r_iso(d):
    """The isolation resistor the design places: R_ISO's nearest value of its
    resistor series."""
    from circuitgen.core.series import nearest
    return nearest(R_ISO, d.board.resistor_series, 10.0, 1e3)


def iso_gain(d, r_iso=R_ISO):
    """DC gain from the op-amp's output to DRIVE into the HV amplifier's
    input resistance."""
    return d.plant.hv_input_ohm / (d.plant.hv_input_ohm + r_iso)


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
#: the clamps' diode pairs (one BAV199 each: the resting diode and the one at
#: int_n)
DIODE_ROLES = ("clamp_hi.diode", "clamp_lo.diode")
#: BAV199 forward voltage, maximum: 1.0 V at 10 mA (0.9 V at 1 mA), the
#: Nexperia data sheet of parts.py (Electrical characteristics, Tj = 25 °C)
VF_MAX_V = 1.0
#: REF5050 initial accuracy ±0.05 % (TI SBOS410, Electrical Characteristics)
VREF_TOL = 0.0005
#: the clamp levels at full overdrive, worst case, lie inside the DRIVE range
#: by at least this fraction of its span
MARGIN_FRACTION = 0.01
#: clamp crossover at most this fraction of the clamp amplifier's bandwidth
_X_FRACTION = 0.25
_G_MIN, _G_MAX = 1.5, 100.0
_R = (10e3, 1e6)          # vref and drv_o see at most ≈ 0.5 mA


def rests_at_rail(comp):
    """A clamp amplifier: away from its clamp level its output goes to a
    rail (its resting diode conducting, the one at int_n reverse-biased), so
    its swing is no headroom to keep."""
    return comp.role in ("clamp_hi.amp", "clamp_lo.amp")


def _vref(d):
    return part("reference", d.parts.reference).vout_v


def _i_err_max(d, ri, tol):
    """The largest ERR current into int_n: ERR at the op-amp's swing, R_i low."""
    op = part("opamp", d.parts.opamp)
    return (d.board.supply_v - op.swing_v) / (ri * (1 - tol))


def _gain_for(alpha, rho, gbw_hz, noise_per_gain, offset):
    """Largest clamp gain G with G·G' ≤ ρ·ω_GBW·_X_FRACTION/α, G' = offset +
    noise_per_gain·G (the clamp amplifier's noise gain)."""
    x = rho * 2 * math.pi * gbw_hz * _X_FRACTION / alpha
    a, b = noise_per_gain, offset
    g = (-b + math.sqrt(b * b + 4 * a * x)) / (2 * a)
    return min(_G_MAX, max(_G_MIN, g))


def design_clamp(d, ri, ci):
    """Resistor values {role: ohms} of the two clamps for an integrator R_i,
    C_i: thresholds set so that the worst-case clamp level at full overdrive
    lies MARGIN_FRACTION of the span inside the DRIVE range."""
    rs_name = d.board.resistor_series
    tm = d.tolerances.matched_resistor
    tr = d.tolerances.resistor
    op = part("opamp", d.parts.opamp)
    vref = _vref(d)
    lo, hi = drive_range(d)
    span = hi - lo
    alpha = 1 / (ri * ci)
    i_max = _i_err_max(d, ri, tr)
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


def _hi(r1, r2, r3, r4, vref):
    """(threshold, gain, noise gain) of the upper clamp."""
    k = r4 / r3
    g = (1 + k) * r2 / (r1 + r2)
    return k * vref / g, g, 1 + k


def _lo(r1, r2, r3, r4, vref):
    """(threshold, gain, noise gain) of the lower clamp."""
    gp = 1 + r4 / r3
    return -vref * r1 / r2, gp * r2 / (r1 + r2), gp


def _corners(fn, vals, vref, tol):
    """Thresholds of ``fn`` at every corner of the resistors' tolerance and
    the reference's: (smallest, largest)."""
    ths = []
    for m in range(32):
        s = [1 + tol * (1 if m >> i & 1 else -1) for i in range(4)]
        v = vref * (1 + VREF_TOL * (1 if m >> 4 & 1 else -1))
        ths.append(fn(*(x * f for x, f in zip(vals, s)), v)[0])
    return min(ths), max(ths)


def clamp_figures(d, ckt):
    """The clamp and isolation figures of a circuit's values (None when the
    circuit has no clamp): thresholds, gains, worst-case levels, the free
    window, crossover and phase margin, leakage, isolation gain."""
    roles = {c.role: c for c in ckt.components}
    need = [f"clamp_{s}.{k}" for s in ("hi", "lo") for k in ("r1", "r2", "r3", "r4", "rs")]
    if any(r not in roles for r in need + ["int.r", "int.c"]):
        return None
    val = lambda r: roles[r].value  # noqa: E731
    tol = lambda r: roles[r].tolerance or 0.0  # noqa: E731
    op = part("opamp", roles["int.amp"].part if "int.amp" in roles else d.parts.opamp)
    vref = _vref(d)
    lo, hi = drive_range(d)
    ri, ci = val("int.r"), val("int.c")
    i_max = _i_err_max(d, ri, tol("int.r"))
    out = {"drive_range_v": [lo, hi], "vref_v": vref, "i_err_max_a": i_max}
    wg = 2 * math.pi * op.gbw_hz
    for side, fn in (("hi", _hi), ("lo", _lo)):
        vals = [val(f"clamp_{side}.r{i}") for i in range(1, 5)]
        th, g, gp = fn(*vals, vref)
        t_min, t_max = _corners(fn, vals, vref, max(tol(f"clamp_{side}.r{i}") for i in range(1, 5)))
        r_s = val(f"clamp_{side}.rs")
        over = (VF_MAX_V + i_max * r_s * (1 + tol(f"clamp_{side}.rs"))) / g
        level = t_max + over if side == "hi" else t_min - over
        inner = t_min if side == "hi" else t_max
        wx = g / (r_s * ci)                      # crossover at r_d → 0
        wa = wg / gp
        pm = 90.0 - math.degrees(math.atan(wx / wa) + math.atan(wx / wg))
        out[side] = {"threshold_v": th, "gain": g, "noise_gain": gp,
                     "threshold_range_v": [t_min, t_max],
                     "level_worst_v": level, "inner_v": inner,
                     "margin_v": (hi - level) if side == "hi" else (level - lo),
                     "crossover_hz": wx / (2 * math.pi), "amp_bandwidth_hz": wa / (2 * math.pi),
                     "phase_margin_deg": pm, "rs_ohm": r_s,
                     "override_a": (d.board.supply_v - op.swing_v - VF_MAX_V) / r_s,
                     # at rest, the amplifier at its rail into the resting diode
                     "rest_current_a": (d.board.supply_v - op.swing_v) / r_s,
                     "full_overdrive_out_v": VF_MAX_V + i_max * r_s * (1 + tol(
                         f"clamp_{side}.rs"))}
    out["window_v"] = [out["lo"]["inner_v"], out["hi"]["inner_v"]]
    diode = next((c for c in ckt.components if c.role in DIODE_ROLES), None)
    if diode is not None:
        dp = part("diode", diode.part)
        # one diode of each pair on int_n, reverse-biased (by V_F at rest)
        out["leak_max_a"] = 2 * dp.ir_max_a
        out["leak_typ_a"] = 2 * dp.ir_typ_a
        # ERR = −I·R_i at equilibrium: the stage moves by I·R_i·(m per V at DRIVE)
        out["leak_position_max_m"] = out["leak_max_a"] * ri * d.plant.dc_gain_m_per_v
        out["leak_position_typ_m"] = out["leak_typ_a"] * ri * d.plant.dc_gain_m_per_v
    if "drive.riso" in roles:
        out["iso_ohm"] = val("drive.riso")
        out["iso_gain"] = iso_gain(d, val("drive.riso"))
    return out
