"""Component selection: from a validated Design to the channel Circuit with
every value from a standard series, and the realized figures against the
request.

Ranges held to (outside them a ParameterError says which value needs what):

* signal resistors 1 kΩ–1 MΩ (gain stages 1 kΩ–100 kΩ), bias resistor
  1 MΩ–1 GΩ, gain resistor of the in-amp 10 Ω–100 kΩ;
* signal capacitors 1 nF–1 µF: C0G up to 220 nF, polypropylene film above
  (circuitgen.catalog); where a time constant needs more C the resistor is
  raised instead, up to 1 MΩ and while its noise power stays under 1 % of
  its path's (budget.FILTER_NOISE_SHARE_MAX).
"""

import math

from circuitgen.analysis import dc_budget as dcbudget
from circuitgen.model.circuit import Circuit
from circuitgen.core.errors import ParameterError
from circuitgen.synth.drive_limits import design_clamp, design_r_iso, iso_gain
from circuitgen.model.parts import PARTS, part
from circuitgen.core.series import nearest, ratio_pair, values

__all__ = ["R_SIGNAL", "R_GAIN", "C_SIGNAL", "R_BIAS", "R_RG", "synthesize",
           "Synthesis", "scaler_gain", "realized_figures", "KEY_ROLES", "FAULT_STEP_V",
           "FAULT_CURRENT_MAX_A", "clamp_leak_ohm", "force_bias_ohm", "protection_series_ohm",
           "R_AVG", "AVG_SOURCE_OHM", "INA_ROLES", "bridge_amps", "ina_gain", "stage_resistors"]

R_SIGNAL = (1e3, 1e6)
R_GAIN = (1e3, 100e3)
#: An inverting stage's input resistor carries its whole input swing to the
#: virtual ground: from 4.02 kΩ, 14.9² V²/4.02 kΩ = 55 mW stays under half a
#: 0.125 W rating (catalog, netlist.resistor_power_ratio); same ratio range.
R_GAIN_INV = (4.02e3, 402e3)
C_SIGNAL = (1e-9, 1e-6)
R_BIAS = (1e6, 1e9)
R_RG = (10.0, 100e3)            # no precision gain resistor under 10 Ω (issue 9)
RG_TOLERANCE = 0.001            # the in-amp's RG (10–20 Ω): thin film 0.1 %, 10 ppm/K
C_RFI_CM = 470e-12              # RFI filter: C_C from each in-amp input to ground, C0G
C_RFI_DIFF = 4.7e-9             # RFI filter: C_D across the inputs (≥ 10 C_C), C0G
R_MATCHED = 10e3
#: input protection of FSENSE (issue 9): the fault it is designed for, a step
#: of the sensor's source behind its capacitance, and the current it may
#: drive into the board (the OPA140's input current rule, TI SBOS498,
#: Absolute Maximum Ratings: signals more than 0.5 V beyond the rails must be
#: current limited to 10 mA), held with a factor FAULT_MARGIN
FAULT_STEP_V = 40.0
FAULT_CURRENT_MAX_A = 10e-3
FAULT_MARGIN = 2.0
#: resistor between the clamp node and the buffer's +IN: SBOS498 (Electrical
#: Overstress, Figure 37) suggests ≈ 1 kΩ in series with the input
R_PIN = 1e3
C_DECOUPLE = 100e-9
C_BULK = 10e-6          # per rail at the board entry (X7R 50 V, catalog)
C_REF_OUT = 4.7e-6      # REF50xx output: datasheet range 1–50 µF (parts.PARTS)
R_BIAS_TOLERANCE = 0.05  # the 100 MΩ class is ±5 % at best (catalog, Vishay RCHR)
#: Two AD8429 in parallel on the bridge (issue 9's noise criterion): each
#: output through R_AVG into SG, the g_L stage's input, which is their
#: average (conductance-weighted) behind R_AVG/2 (docs/stages.md, section 3)
R_AVG = 100.0
AVG_SOURCE_OHM = R_AVG / 2
#: (in-amp, its RG, its averaging resistor) roles of the two bridge amplifiers
INA_ROLES = (("ina.amp", "ina.rg", "ina.ravg_a"), ("ina.amp_b", "ina.rg_b", "ina.ravg_b"))


class Synthesis:
    """The circuit and its realized figures."""

    def __init__(self, design, circuit, realized, alpha_source):
        self.design = design
        self.circuit = circuit
        self.realized = realized
        self.alpha_source = alpha_source


def _rc_pair(tau, d, what, param, value, unit, to_param, r_max=R_SIGNAL[1]):
    """(R, C) from the design's series with R·C nearest ``tau``; R in
    R_SIGNAL and at most ``r_max`` (its noise limit), C in C_SIGNAL. Ties go
    to R nearest 20 kΩ."""
    r_hi = min(R_SIGNAL[1], r_max)
    best = None
    for c in values(d.board.capacitor_series, *C_SIGNAL):
        r_ideal = tau / c
        if not R_SIGNAL[0] / 1.05 <= r_ideal <= r_hi * 1.05:
            continue
        r = nearest(r_ideal, d.board.resistor_series, R_SIGNAL[0], r_hi)
        err = abs(math.log(r * c / tau))
        key = (round(err, 6), abs(math.log(r / 20e3)))
        if best is None or key < best[0]:
            best = (key, r, c)
    if best is None:
        lo = to_param(r_hi * C_SIGNAL[1])
        hi = to_param(R_SIGNAL[0] * C_SIGNAL[0])
        raise ParameterError(param, f"{value:g} {unit}",
                             f"{what} needs R·C = {tau:.3g} s, outside R 1 kΩ–{r_hi / 1e3:.4g} kΩ "
                             f"× C 1 nF–1 µF; accepted {lo:.3g} to {hi:.3g} {unit}")
    return best[1], best[2]


def _scaler(ckt, d, g, src, dst, role, tol, r_src=0.0):
    """A gain stage dst = g·src with one op-amp; returns the realized gain.
    ``r_src``: the source resistance of ``src`` (the in-amps' averaging
    network), in series with an inverting stage's R_in or a divider's R_a:
    their pair is chosen with it."""
    op = d.parts.opamp
    rs = d.board.resistor_series
    stage = "scaling"
    if not 0.01 <= abs(g) <= 100:
        raise ParameterError(f"g_{role[-1]}", f"{g:.4g}",
                             "path gain must satisfy 0.01 ≤ |g| ≤ 100 (gain-stage resistors "
                             "1 kΩ–100 kΩ); check the sensor sensitivities and plant.dc_gain_m_per_v")
    n = f"{role}_n"
    if g < 0:
        rf, ri = ratio_pair(-g, rs, *R_GAIN_INV, b_add=r_src)
        ckt.add("R", (src, n), stage, f"{role}.rin", value=ri, series=rs, tolerance=tol)
        ckt.add("R", (n, dst), stage, f"{role}.rf", value=rf, series=rs, tolerance=tol)
        ckt.add("U", ("0", n, dst, "VCC", "VEE"), stage, f"{role}.amp", part=op)
        return -rf / (ri + r_src)
    if abs(g - 1) < 1e-9:
        ckt.add("U", (src, dst, dst, "VCC", "VEE"), stage, f"{role}.amp", part=op)
        return 1.0
    if g > 1:
        rf, rg = ratio_pair(g - 1, rs, *R_GAIN)
        ckt.add("U", (src, n, dst, "VCC", "VEE"), stage, f"{role}.amp", part=op)
        ckt.add("R", (dst, n), stage, f"{role}.rf", value=rf, series=rs, tolerance=tol)
        ckt.add("R", (n, "0"), stage, f"{role}.rg", value=rg, series=rs, tolerance=tol)
        return 1 + rf / rg
    ra, rb = ratio_pair(1 / g - 1, rs, *R_GAIN, a_add=r_src)
    p = f"{role}_p"
    ckt.add("R", (src, p), stage, f"{role}.ra", value=ra, series=rs, tolerance=tol)
    ckt.add("R", (p, "0"), stage, f"{role}.rb", value=rb, series=rs, tolerance=tol)
    ckt.add("U", (p, dst, dst, "VCC", "VEE"), stage, f"{role}.amp", part=op)
    return rb / (ra + r_src + rb)


def _second_inamp(ckt, part_name, rg, rs, tol):
    """The second in-amp on SGP/SGN with its RG, and the averaging network
    from both outputs (sga, sgb) into SG; returns the in-amp."""
    amp_b = ckt.add("U", ("SGP", "SGN", "rg1b", "rg2b", "0", "sgb", "VCC", "VEE"), "bridge_amp",
                    "ina.amp_b", part=part_name)
    ckt.add("R", ("rg1b", "rg2b"), "bridge_amp", "ina.rg_b", value=rg, series=rs,
            tolerance=RG_TOLERANCE)
    ckt.add("R", ("sga", "SG"), "bridge_amp", "ina.ravg_a", value=R_AVG, series=rs, tolerance=tol)
    ckt.add("R", ("sgb", "SG"), "bridge_amp", "ina.ravg_b", value=R_AVG, series=rs, tolerance=tol)
    return amp_b


def scaler_realized(g, rs, r_src=0.0):
    """The gain _scaler realizes for a requested ``g`` from series ``rs``
    behind a source resistance ``r_src``."""
    if g < 0:
        rf, ri = ratio_pair(-g, rs, *R_GAIN_INV, b_add=r_src)
        return -rf / (ri + r_src)
    if abs(g - 1) < 1e-9:
        return 1.0
    if g > 1:
        rf, rg = ratio_pair(g - 1, rs, *R_GAIN)
        return 1 + rf / rg
    ra, rb = ratio_pair(1 / g - 1, rs, *R_GAIN, a_add=r_src)
    return rb / (ra + r_src + rb)


def synthesize(d):
    """Build the channel for a validated design."""
    if d.alpha is None:
        from circuitgen.model import ideal                 # python-control: only for the optimum
        alpha, zeta = ideal.optimal_alpha(d)
        alpha_source = (f"optimal IFF gain from the plant's root locus: α = {alpha:.4g} 1/s "
                        f"maximises the smallest closed-loop damping ratio ({zeta:.3f})")
    else:
        alpha, alpha_source = d.alpha, "requested"
    rs, cs = d.board.resistor_series, d.board.capacitor_series
    tr, tc = d.tolerances.resistor, d.tolerances.capacitor
    ckt = Circuit("circuitgen_channel")
    fb = part("force_buffer", d.parts.force_buffer)
    ina = part("bridge_amp", d.parts.bridge_amp)
    ref = part("reference", d.parts.reference)
    op = d.parts.opamp

    # 1. force-sensor buffer: JFET follower; Rb with the sensor's C is the
    #    parasitic high-pass of Eq. 11. Its +IN is the protected node fin
    #    (section 9: FSENSE - R_limit - clamp - R_pin - fin).
    rb_val = nearest(d.force.bias_resistor_ohm, rs, *R_BIAS)
    if abs(math.log(rb_val / d.force.bias_resistor_ohm)) > 0.05:
        raise ParameterError("force.bias_resistor_ohm", f"{d.force.bias_resistor_ohm:g}",
                             "must be 1 MΩ to 1 GΩ")
    ckt.add("R", ("FSENSE", "0"), "force_buffer", "force.rbias", value=rb_val,
            series=rs, tolerance=R_BIAS_TOLERANCE)
    ckt.add("U", ("fin", "VF", "VF", "VCC", "VEE"), "force_buffer", "force.amp",
            part=fb.name)

    # 2. bridge: completion resistors and the 5 V excitation.
    gauge = d.strain.gauge_ohm
    ckt.add("U", ("VCC", "vref", "0", "ref_nr"), "bridge", "exc.ref", part=ref.name)
    ckt.add("C", ("vref", "0"), "bridge", "exc.cref", value=C_REF_OUT, series=cs,
            tolerance=0.1)
    ckt.add("C", ("ref_nr", "0"), "bridge", "exc.cnr", value=ref.c_nr_f, series=cs,
            tolerance=0.1)
    ckt.add("U", ("vref", "SGEXC", "SGEXC", "VCC", "VEE"), "bridge", "exc.amp", part=op)
    ckt.add("R", ("SGEXC", "SGP"), "bridge", "bridge.dummy1", value=gauge,
            series="bridge completion", tolerance=d.tolerances.bridge_completion)
    ckt.add("R", ("SGN", "0"), "bridge", "bridge.dummy2", value=gauge,
            series="bridge completion", tolerance=d.tolerances.bridge_completion)
    #    bridge-zero trim: its parts are placed after the rest (step 9), so
    #    that the references of the board before it stay as they were.
    r_bal = dcbudget.balance_resistor(d, rs)

    # 3. bridge amplifier: G1 = 1 + K/RG ≤ 601 (RG ≥ 10 Ω), low enough for the
    #    untrimmed bridge; the rest of strain.amp_gain is in the g_L stage.
    #    RFI filter on its inputs: C_D across, C_C to ground, with the
    #    bridge's own 175 Ω per side (no resistor, no added noise).
    #    Two in-amps in parallel on the bridge nodes (the second is placed
    #    last, step 11, so that the other references stay as they were), each
    #    output into SG through R_AVG: their uncorrelated e_n and RG noise
    #    fall by √2 in the average (docs/stages.md, section 3).
    g1 = dcbudget.first_stage_gain(d)
    rg = ina.gain_k_ohm / (g1 - 1)
    ckt.add("U", ("SGP", "SGN", "rg1", "rg2", "0", "sga", "VCC", "VEE"), "bridge_amp",
            "ina.amp", part=ina.name)
    tg = d.tolerances.gain_resistor
    ckt.add("R", ("rg1", "rg2"), "bridge_amp", "ina.rg", value=rg, series=rs,
            tolerance=RG_TOLERANCE)
    amp_gain = 1 + ina.gain_k_ohm / rg
    k_load = dcbudget.load_factor(gauge, r_bal, dcbudget.TRIM_OHM)

    # 4. path gains: A = g_L·SG, B = g_H·VF. g_L is referred to the strain
    #    signal at the designed bridge gain strain.amp_gain: the stage makes
    #    up A_v/(G1·k_load), the realized first stage and R_bal's loading.
    g_l_req, g_h_req = d.g_l, d.g_h
    g_stage = g_l_req * d.strain.amp_gain / (amp_gain * k_load)
    if abs(g_stage) > 100:
        raise ParameterError("strain.gauge_tolerance", f"{d.strain.gauge_tolerance:g}",
                             f"the untrimmed bridge offset ({1e3 * dcbudget.design_offset_v(d):.3g} "
                             f"mV) allows an in-amp gain of {g1:.3g} only, which leaves "
                             f"{g_stage:.3g} (over 100) for the g_L stage; accepted: gauges "
                             "matched well enough for G1 ≥ A_v·g_L/100")
    _scaler(ckt, d, g_stage, "SG", "A", "gain_l", tg, r_src=AVG_SOURCE_OHM)
    _scaler(ckt, d, g_h_req, "VF", "B", "gain_h", tg)

    # 5. complementary filter: X = (A + sRC·B)/(1 + sRC), so F_L + F_H = 1
    #    for any R and C.
    wc = 2 * math.pi * d.fc_hz
    from circuitgen.analysis.noise_budget import filter_resistor_max
    #    (its noise bound against the strain path with both in-amps: the
    #    second is placed in step 11, so a copy with it is asked)
    probe = Circuit(ckt.name, ckt.ports, list(ckt.components))
    _second_inamp(probe, ina.name, rg, rs, tr)
    rc, cc = _rc_pair(1 / wc, d, "crossover", "fc", d.fc_hz, "Hz",
                      lambda tau: 1 / (2 * math.pi * tau),
                      r_max=filter_resistor_max(d, probe, d.fc_hz))
    ckt.add("R", ("A", "X"), "filter", "filter.r", value=rc, series=rs, tolerance=tr)
    ckt.add("C", ("B", "X"), "filter", "filter.c", value=cc, series=cs, tolerance=tc)

    # 6. summing stage: POS = X (buffered); ERR = POS − REF.
    tm = d.tolerances.matched_resistor
    ckt.add("U", ("X", "POS", "POS", "VCC", "VEE"), "summing", "pos.amp", part=op)
    ckt.add("R", ("REF", "sum_n"), "summing", "err.r1", value=R_MATCHED, series=rs, tolerance=tm)
    ckt.add("R", ("sum_n", "ERR"), "summing", "err.r2", value=R_MATCHED, series=rs, tolerance=tm)
    ckt.add("R", ("POS", "sum_p"), "summing", "err.r3", value=R_MATCHED, series=rs, tolerance=tm)
    ckt.add("R", ("sum_p", "0"), "summing", "err.r4", value=R_MATCHED, series=rs, tolerance=tm)
    ckt.add("U", ("sum_p", "sum_n", "ERR", "VCC", "VEE"), "summing", "err.amp", part=op)

    # 7. integrator: DRIVE = −ERR/(s Ri Ci) = (α/s)(REF − POS).
    #    The isolation resistor's divider into the HV amplifier's input
    #    (limits.iso_gain, 0.5 % at the defaults) is part of the realized α.
    r_iso = design_r_iso(d)
    ri, ci = _rc_pair(1 / alpha, d, "integrator gain", "alpha", alpha, "1/s",
                      lambda tau: 1 / tau)
    cv = design_clamp(d, ri, ci)
    #    The op-amp drives the cable through R_iso, feedback taken before it
    #    (circuitgen/limits.py).
    ckt.add("R", ("ERR", "int_n"), "integrator", "int.r", value=ri, series=rs, tolerance=tr)
    ckt.add("C", ("int_n", "drv_o"), "integrator", "int.c", value=ci, series=cs, tolerance=tc)
    ckt.add("U", ("0", "int_n", "drv_o", "VCC", "VEE"), "integrator", "int.amp", part=op)
    ckt.add("R", ("drv_o", "DRIVE"), "integrator", "drive.riso", value=r_iso, series=rs,
            tolerance=tr)
    #    Two clamp amplifiers hold drv_o inside the HV amplifier's input
    #    range by currents into int_n, each through R_s and a BAV199 pair
    #    whose other diode rests the node x at one V_F beyond ground (anti-
    #    windup: the integrator itself stops; the diode at int_n keeps a fixed
    #    bias, so α does not change), circuitgen/limits.py.
    dname = part("diode", d.parts.diode).name
    for side, p_node, n_node, o_node, x_node in (("hi", "clh_p", "clh_n", "clh_o", "clh_x"),
                                                  ("lo", "cll_p", "cll_n", "cll_o", "cll_x")):
        nodes = ({"r1": ("drv_o", p_node), "r2": (p_node, "0"), "r3": ("vref", n_node),
                  "r4": (n_node, o_node)} if side == "hi" else
                 {"r1": ("drv_o", p_node), "r2": ("vref", p_node), "r3": (n_node, "0"),
                  "r4": (n_node, o_node)})
        for k, nn in nodes.items():
            ckt.add("R", nn, "integrator", f"clamp_{side}.{k}", value=cv[f"clamp_{side}.{k}"],
                    series=rs, tolerance=tm)
        ckt.add("U", (p_node, n_node, o_node, "VCC", "VEE"), "integrator",
                f"clamp_{side}.amp", part=op)
        ckt.add("R", (o_node, x_node), "integrator", f"clamp_{side}.rs",
                value=cv[f"clamp_{side}.rs"], series=rs, tolerance=tr)
        #    pins A, K, CA: upper D1 0 → clh_x (rest), D2 clh_x → int_n;
        #    lower D1 int_n → cll_x, D2 cll_x → 0 (rest)
        ckt.add("U", ("0", "int_n", x_node) if side == "hi" else ("int_n", "0", x_node),
                "integrator", f"clamp_{side}.diode", part=dname)

    # 8. decoupling: 10 µF bulk per rail at the board entry, and 100 nF from
    #    each rail pin of every part to ground.
    for rail in ("VCC", "VEE"):
        ckt.add("C", (rail, "0"), "supply", f"bulk.{rail.lower()}", value=C_BULK,
                series=cs, tolerance=0.1)
    for u in [c for c in ckt.components if c.kind == "U" and not c.role.endswith(".diode")]:
        rails = ("VCC",) if u.part == ref.name else ("VCC", "VEE")
        for rail in rails:
            ckt.add("C", (rail, "0"), "supply", f"dec.{u.ref}.{rail.lower()}",
                    value=C_DECOUPLE, series=cs, tolerance=0.1)

    # 9. input protection of FSENSE (placed last so that the other parts keep
    #    their references): R_limit holds the current of a FAULT_STEP_V step
    #    of the sensor's source to FAULT_CURRENT_MAX_A / FAULT_MARGIN; the
    #    BAV199 clamps the node fclamp to a diode drop beyond the rails; R_pin
    #    limits the buffer pin's current when that drop exceeds the 0.5 V of
    #    the OPA140's rating (docs/stages.md, input protection).
    r_lim_min = (FAULT_STEP_V - d.board.supply_v) * FAULT_MARGIN / FAULT_CURRENT_MAX_A
    r_lim = min(v for v in values(rs, r_lim_min, 100 * r_lim_min) if v >= r_lim_min * (1 - 1e-9))
    ckt.add("R", ("FSENSE", "fclamp"), "force_buffer", "force.rlimit", value=r_lim,
            series=rs, tolerance=tr)
    ckt.add("U", ("VEE", "VCC", "fclamp"), "force_buffer", "force.clamp",
            part=part("diode", d.parts.diode).name)
    ckt.add("R", ("fclamp", "fin"), "force_buffer", "force.rpin", value=nearest(R_PIN, rs),
            series=rs, tolerance=tr)

    # 10. the bridge-zero trim and the in-amp's RFI filter (steps 2 and 3):
    #     a multi-turn trimmer across the excitation (two R components, their
    #    sum the trimmer, their split the setting; mid on the nominal board)
    #    and R_bal from its wiper into SGP (dcbudget); C_D across the in-amp
    #    inputs and C_C from each to ground, on the bridge's own 175 Ω.
    tb = d.tolerances.bridge_completion
    #    (the halves carry no tolerance: their split is a setting, and the
    #    Monte Carlo's boards are untrimmed, wiper at mid)
    ckt.add("R", ("SGEXC", "trim_w"), "bridge", "trim.upper", value=dcbudget.TRIM_OHM / 2,
            series="trimmer")
    ckt.add("R", ("trim_w", "0"), "bridge", "trim.lower", value=dcbudget.TRIM_OHM / 2,
            series="trimmer")
    ckt.add("R", ("trim_w", "SGP"), "bridge", "trim.rbal", value=r_bal,
            series=rs, tolerance=tb)

    ckt.add("C", ("SGP", "SGN"), "bridge_amp", "rfi.cd", value=C_RFI_DIFF, series=cs,
            tolerance=tc)
    ckt.add("C", ("SGP", "0"), "bridge_amp", "rfi.ccp", value=C_RFI_CM, series=cs, tolerance=tc)
    ckt.add("C", ("SGN", "0"), "bridge_amp", "rfi.ccn", value=C_RFI_CM, series=cs, tolerance=tc)

    # 11. the second in-amp (step 3) on the same bridge nodes, after the RFI
    #     filter, with its own RG of the same value, its decoupling, and the
    #     averaging network: each output through R_AVG into SG. 1 % parts are
    #     enough: their mismatch only weights the two gains (which differ by
    #     their RG and gain errors, < 0.4 %) and the two offsets (whose
    #     average stays within the worst of them); see docs/stages.md.
    amp_b = _second_inamp(ckt, ina.name, rg, rs, tr)
    for rail in ("VCC", "VEE"):
        ckt.add("C", (rail, "0"), "supply", f"dec.{amp_b.ref}.{rail.lower()}",
                value=C_DECOUPLE, series=cs, tolerance=0.1)

    realized = realized_figures(d, ckt, alpha)
    return Synthesis(d, ckt, realized, alpha_source)


#: Roles without which a circuit is not this board (read-back refuses it).
KEY_ROLES = {
    "force.rbias": "force-sensor bias resistor", "force.amp": "force-sensor buffer",
    "exc.ref": "excitation reference", "exc.amp": "excitation buffer",
    "bridge.dummy1": "bridge completion resistor SGEXC–SGP",
    "bridge.dummy2": "bridge completion resistor SGN–0",
    "ina.amp": "bridge amplifier", "ina.rg": "bridge amplifier gain resistor RG",
    "ina.amp_b": "second bridge amplifier", "ina.rg_b": "second bridge amplifier's RG",
    "ina.ravg_a": "averaging resistor, first in-amp output to SG",
    "ina.ravg_b": "averaging resistor, second in-amp output to SG",
    "trim.upper": "bridge trimmer, SGEXC to wiper", "trim.lower": "bridge trimmer, wiper to 0",
    "trim.rbal": "bridge balance resistor, wiper to SGP",
    "gain_l.amp": "g_L stage op-amp", "gain_h.amp": "g_H stage op-amp",
    "filter.r": "complementary-filter resistor", "filter.c": "complementary-filter capacitor",
    "pos.amp": "POS buffer", "err.r1": "difference-amplifier resistor REF–sum_n",
    "err.r2": "difference-amplifier resistor sum_n–ERR",
    "err.r3": "difference-amplifier resistor POS–sum_p",
    "err.r4": "difference-amplifier resistor sum_p–0", "err.amp": "difference amplifier",
    "int.r": "integrator resistor", "int.c": "integrator capacitor", "int.amp": "integrator op-amp",
    "drive.riso": "DRIVE isolation resistor", "clamp_hi.amp": "upper DRIVE clamp amplifier",
    "clamp_lo.amp": "lower DRIVE clamp amplifier",
}


def bridge_amps(ckt):
    """([(in-amp, its RG, weight)], r_src) of the bridge amplifiers averaged
    into SG: each weight its averaging resistor's conductance over their sum
    (SG is the weighted mean of the outputs), r_src the network's Thevenin
    resistance 1/Σ(1/R_avg). A board without the network (one in-amp driving
    SG): [(in-amp, RG, 1.0)], 0."""
    have = [(ckt.by_role(a), ckt.by_role(g), _role(ckt, r)) for a, g, r in INA_ROLES
            if _role(ckt, a) is not None and _role(ckt, g) is not None]
    if len(have) < 2 or any(r is None for *_x, r in have):
        amp, rg, _r = have[0]
        return [(amp, rg, 1.0)], 0.0
    cond = [1 / r.value for *_x, r in have]
    tot = sum(cond)
    return [(a, g, c / tot) for (a, g, _r), c in zip(have, cond)], 1 / tot


def ina_gain(ckt):
    """The bridge amplifier's gain V(SG)/(V(SGP) − V(SGN)): the weighted mean
    of the in-amps' 1 + K/RG."""
    amps, _r = bridge_amps(ckt)
    return sum(w * (1 + PARTS[a.part].gain_k_ohm / g.value) for a, g, w in amps)


def stage_resistors(ckt, prefix):
    """{role suffix: value} of a path-gain stage's resistors, with the source
    resistance of its input folded in: the g_L stage's input SG is the
    averaging network's R_AVG/2, in series with an inverting stage's R_in or
    a divider's R_a, or (key ``rsrc``) in series with a non-inverting input."""
    roles = {c.role.split(".", 1)[1]: c.value for c in ckt.components
             if c.role.startswith(prefix + ".") and c.kind == "R"}
    r_src = bridge_amps(ckt)[1] if prefix == "gain_l" else 0.0
    if r_src:
        if "rin" in roles:
            roles["rin"] += r_src
        elif "ra" in roles:
            roles["ra"] += r_src
        else:
            roles["rsrc"] = r_src
    return roles


def scaler_gain(ckt, prefix):
    """Gain of the path-gain stage ``prefix`` (``gain_l``/``gain_h``) from
    the values in ``ckt``, by the topology its roles name (see _scaler),
    with its input's source resistance (:func:`stage_resistors`)."""
    roles = stage_resistors(ckt, prefix)
    if "rin" in roles:
        return -roles["rf"] / roles["rin"]
    if "rg" in roles:
        return 1 + roles["rf"] / roles["rg"]
    if "ra" in roles:
        return roles["rb"] / (roles["ra"] + roles["rb"])
    return 1.0


def difference_gains(ckt):
    """(k_ref, k_pos) of ERR = k_pos·POS − k_ref·REF, from the four resistors."""
    r1, r2, r3, r4 = (ckt.by_role(f"err.r{i}").value for i in (1, 2, 3, 4))
    return r2 / r1, r4 / (r3 + r4) * (1 + r2 / r1)


def _role(ckt, role):
    """The component of ``role``, None when the circuit has none (a board
    read back without its input protection)."""
    found = [c for c in ckt.components if c.role == role]
    return found[0] if len(found) == 1 else None


def clamp_leak_ohm(ckt):
    """Small-signal resistance of the FSENSE clamp to AC ground: its two
    diodes' leakage resistances (reverse biased by the rails, each the
    BAV199's V_R/I_R at its typical reverse current) in parallel; inf
    without a clamp."""
    c = _role(ckt, "force.clamp")
    if c is None or c.part not in PARTS or not hasattr(PARTS[c.part], "r_leak_ohm"):
        return math.inf
    return PARTS[c.part].r_leak_ohm / 2


def protection_series_ohm(ckt):
    """R_limit + R_pin between FSENSE and the buffer's +IN (0 without them)."""
    return sum(c.value for c in (_role(ckt, "force.rlimit"), _role(ckt, "force.rpin"))
               if c is not None)


def force_bias_ohm(ckt):
    """The resistance that, with the sensor's C, sets f_hp: R_b in parallel
    with the clamp's leakage resistance seen through R_limit."""
    rb = ckt.by_role("force.rbias").value
    rl = _role(ckt, "force.rlimit")
    leak = clamp_leak_ohm(ckt) + (rl.value if rl is not None else 0.0)
    return rb if math.isinf(leak) else rb * leak / (rb + leak)


def realized_figures(d, ckt, alpha):
    """The figures the values of ``ckt`` realize, beside the request: α
    (with the difference amplifier's POS gain), f_c, g_H, g_L (referred to
    the designed bridge gain strain.amp_gain: the g_L stage × G1 × the
    balance network's loading / A_v), bridge gain (the in-amps' G1, the
    weighted mean of the two averaged into SG, :func:`ina_gain`, against
    the first-stage gain the design asks, dcbudget.first_stage_gain), f_hp
    (R_b with the input clamp's leakage resistance, :func:`force_bias_ohm`)
    and the difference amplifier's balance k_ref/k_pos − 1 (0 when matched)."""
    by = ckt.by_role
    amp_gain = ina_gain(ckt)
    up, lo = by("trim.upper").value, by("trim.lower").value
    k_load = dcbudget.load_factor(d.strain.gauge_ohm, by("trim.rbal").value, up + lo,
                                  lo / (up + lo))
    g_l = scaler_gain(ckt, "gain_l") * amp_gain * k_load / d.strain.amp_gain
    k_ref, k_pos = difference_gains(ckt)
    # DRIVE = drv_o·R_in/(R_in + R_iso) into the HV amplifier's input
    iso = iso_gain(d, by("drive.riso").value) if any(
        c.role == "drive.riso" for c in ckt.components) else 1.0
    out = {
        "alpha": {"requested": alpha, "realized": k_pos * iso / (by("int.r").value
                                                                 * by("int.c").value),
                  "unit": "1/s"},
        "fc": {"requested": d.fc_hz,
               "realized": 1 / (2 * math.pi * by("filter.r").value * by("filter.c").value),
               "unit": "Hz"},
        "g_h": {"requested": d.g_h, "realized": scaler_gain(ckt, "gain_h"), "unit": "V/V"},
        "g_l": {"requested": d.g_l, "realized": g_l, "unit": "V/V"},
        "bridge_gain": {"requested": dcbudget.first_stage_gain(d), "realized": amp_gain,
                        "unit": "V/V"},
        "f_hp": {"requested": d.f_hp_hz,
                 "realized": 1 / (2 * math.pi * force_bias_ohm(ckt) * d.force.capacitance_f),
                 "unit": "Hz"},
    }
    for v in out.values():
        v["error_pct"] = 100 * (v["realized"] / v["requested"] - 1)
    out["diff_balance"] = {"requested": 0.0, "realized": k_ref / k_pos - 1, "unit": "",
                           "error_pct": 100 * (k_ref / k_pos - 1)}
    return out
