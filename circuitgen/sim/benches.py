"""Testbenches: a channel of a build folder inside its sensors, its plant
and its stimuli, as :class:`~circuitgen.sim.deck.Deck` objects.

A bench includes the build's own ``models.lib`` and ``channel.cir`` (or
carries a variant of the channel emitted from ``Circuit.with_values`` as an
inline subcircuit), so what is simulated is what the folder holds. The
sensors are modelled as the paper describes them:

* force sensor (Fig. 7, Eqs. 19–20): an open-circuit voltage behind its
  capacitance C;
* strain gauges (Eq. 6, Fig. 4): two resistances R_g(1 + δ) whose change δ
  follows the displacement, each as the noisy R_g in series with a
  noiseless source δ·V(R_g); their output is proportional to the
  excitation V(SGEXC) that the board applies, so a fault in the
  excitation is a fault in the strain path;
* displacement: a node whose voltage is the displacement in µm, driven by
  a source (the board alone) or by the plant (the loop).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from circuitgen.analysis.bridge import lead_ohm
from circuitgen.analysis.clamp import CABLE_F
from circuitgen.core.units import spice_value as sv
from circuitgen.io.folder import CHANNEL_FILE, MODELS_FILE
from circuitgen.io.spice import CHANNEL, LEAD_MIN_OHM
from circuitgen.model.circuit import CABLE_PORTS, rest_node
from circuitgen.model.design import Design
from circuitgen.sim.deck import Deck
from circuitgen.synth.force_detect import (C_SENSOR_TOLERANCE, FORCE_CABLE_F_PER_M,
                                           FORCE_CABLE_MAX_M)

__all__ = ["gauge_lines", "plant_lines", "input_lines", "hv_current_limit", "channel_deck",
           "corners_deck", "loop_deck", "instance_line", "protection_deck", "fault_deck",
           "OPEN_GAUGE_CASES", "FORCE_OPEN_CASES", "PROTECTION_CASES", "PROTECTION_RISE_S",
           "force_open_deck", "UM"]

#: Displacement nodes are in µm: 1 V = 1 µm.
UM = 1e-6


def _files(folder: Path, channel: bool = True) -> list[Path]:
    return [folder / MODELS_FILE] + ([folder / CHANNEL_FILE] if channel else [])


def instance_line(name: str, ports: Sequence[str], subckt: str = CHANNEL,
                  suffix: str = "", shared: Sequence[str] = ("VCC", "VEE"),
                  driven: Sequence[str] = ()) -> str:
    """``X<name>`` of the channel with its ports; ``suffix`` renames every
    port net but the ``shared`` ones (several channels in one deck). A port
    beyond the nine that the bench does not drive (not in ``driven``) is
    tied where design.json's ``ports`` says it rests (REFN at 0:
    model.circuit.rest_node); the gauges' third wires (CABLE_PORTS) are
    always the bench's own: :func:`gauge_lines` closes them through the cable."""
    nets = {p: p if p in shared or not suffix else f"{p}{suffix}" for p in ports}
    own = tuple(driven) + CABLE_PORTS
    nodes = [nets[p] if p in own else (rest_node(p, nets) or nets[p]) for p in ports]
    return f"X{name} {' '.join(nodes)} {subckt}"


def gauge_lines(design: Design, d_node: str, sgp: str = "SGP", sgn: str = "SGN",
                sgexc: str = "SGEXC", tag: str = "", sgpc: str | None = None,
                sgnc: str | None = None) -> list[str]:
    """The two active gauges of the half bridge (gauge 1 SGP–0, gauge 2
    SGEXC–SGN) with δ = k·d: k = 2 S_b / V_b, S_b = S_s/A_v the bridge
    sensitivity at the design's excitation V_b, so V(SGP) − V(SGN) = S_b·d
    at V(SGEXC) = V_b and in proportion to V(SGEXC) otherwise.

    Each gauge is three-wire, through the cable (``strain.cable_length_m``
    × ``cable_ohm_per_m`` per conductor, one resistor ``RLEAD…`` each): gauge
    1's far end ``g1t`` reached by the sense lead from SGP (RLEADP) and by
    the third wire from SGPC (RLEADPC, completion resistor 1's arm), its
    other end ``g1b`` returned to ground (RLEADG, gauge 1's arm); gauge 2's
    top ``g2t`` fed from SGEXC (RLEADE, gauge 2's arm), its far end ``g2b``
    sensed by SGN (RLEADN) and reached by the third wire from SGNC
    (RLEADNC, completion resistor 2's arm). The cable carries no noise of
    the board's (its Johnson noise is the cable's: verify reports it apart)."""
    st = design.strain
    k = 2 * st.sensitivity_v_per_m / st.amp_gain / st.excitation_v * UM   # per µm
    r = sv(st.gauge_ohm)
    sgpc = f"SGPC{tag}" if sgpc is None else sgpc
    sgnc = f"SGNC{tag}" if sgnc is None else sgnc
    rl = sv(max(lead_ohm(design), LEAD_MIN_OHM))
    t = tag
    return [f"* strain gauges: {st.gauge_ohm:g} Ohm, relative change {k:.6g} per um of displacement",
            f"* three-wire, through {st.cable_length_m:g} m of cable, {rl} Ohm per conductor",
            f"RGAUGE1{t} g1t{t} g1{t} {r}",
            f"BGAUGE1{t} g1{t} g1b{t} V={k:.8g}*V({d_node})*V(g1t{t},g1{t})",
            f"RLEADP{t} {sgp} g1t{t} {rl}",
            f"RLEADPC{t} {sgpc} g1t{t} {rl}",
            f"RLEADG{t} g1b{t} 0 {rl}",
            f"RGAUGE2{t} g2t{t} g2{t} {r}",
            f"BGAUGE2{t} g2{t} g2b{t} V={k:.8g}*V({d_node})*V(g2t{t},g2{t})",
            f"RLEADE{t} {sgexc} g2t{t} {rl}",
            f"RLEADN{t} {sgn} g2b{t} {rl}",
            f"RLEADNC{t} {sgnc} g2b{t} {rl}"]


def _supplies(design: Design) -> list[str]:
    v = design.board.supply_v
    return [f"VCC VCC 0 DC {sv(v)}", f"VEE VEE 0 DC {sv(-v)}"]


def _board_alone(design: Design, suffix: str, ref_ac: float, strain_d: str,
                 force_d: str) -> list[str]:
    """Sources and sensors around one channel whose DRIVE is left open.

    REF is the AC source less DRIVE (``EREF``): a DC servo around the open
    integrator, so that the operating point is DRIVE ≈ 0 with both DRIVE
    clamps at rest whatever route ngspice takes to it (with the clamps'
    diodes on int_n its Newton iteration does not always converge and falls
    back to the transient op, which an open integrator does not settle).
    What the decks measure is unchanged: the integrator as DRIVE/(REF − POS)
    of the node voltages, the sensor paths at POS upstream of it."""
    s = suffix
    sf = design.force.sensitivity_v_per_m * UM
    lines = [f"VREF{s} refac{s} 0 DC 0 AC {ref_ac:g}",
             f"EREF{s} REF{s} refac{s} DRIVE{s} 0 -1"]
    lines += [f"EFS{s} fsrc{s} 0 {force_d} 0 {sf:.8g}" if force_d != "0"
              else f"VFS{s} fsrc{s} 0 DC 0",
              f"CSENSE{s} fsrc{s} FSENSE{s} {sv(design.force.capacitance_f)}"]
    lines += gauge_lines(design, strain_d, f"SGP{s}", f"SGN{s}", f"SGEXC{s}", tag=s)
    return lines


def channel_deck(name: str, title: str, folder: Path, design: Design, ports: Sequence[str],
                 analyses: Sequence[str], *, ref_ac: float = 0.0,
                 displacement: str | None = None, saves: Sequence[str] = ()) -> Deck:
    """One channel, DRIVE open: REF with AC ``ref_ac``; ``displacement``
    None, 'strain' or 'force': a source VD (node ``dsrc``, AC 1 µm) moves
    the gauges or the force sensor."""
    lines = _supplies(design)
    lines.append(f"VD dsrc 0 DC 0 AC {1 if displacement else 0}")
    lines += _board_alone(design, "", ref_ac,
                          "dsrc" if displacement == "strain" else "0",
                          "dsrc" if displacement == "force" else "0")
    lines.append(instance_line("1", ports))
    lines += input_lines(design, cable=True)
    return Deck(name, title, _files(folder), lines, list(analyses), list(saves))


def corners_deck(name: str, title: str, folder: Path, design: Design,
                 variants: Sequence[tuple[str, str, str, Sequence[str]]], analyses: Sequence[str],
                 saves: Sequence[str] = ()) -> Deck:
    """Several variants of the channel in one deck, each as two instances:
    ``X<k>s`` whose gauges follow VD and ``X<k>f`` whose force sensor does.
    ``variants``: list of (key, subckt text, subckt name, ports)."""
    lines = _supplies(design) + ["VD dsrc 0 DC 0 AC 1"]
    for key, text, sub, ports in variants:
        lines += text.rstrip("\n").splitlines()
        for path, sd, fd in (("s", "dsrc", "0"), ("f", "0", "dsrc")):
            sfx = f"_{key}{path}"
            lines += _board_alone(design, sfx, 0.0, sd, fd)
            lines.append(instance_line(f"{key}{path}", ports, sub, sfx))
    return Deck(name, title, _files(folder, channel=False), lines, list(analyses), list(saves))


def plant_lines(design: Design, drive: str = "DRIVE", prefix: str = "P",
                effective: str | None = None) -> list[str]:
    """The stage, its sensors and the HV amplifier as native elements.

    * HV amplifier: its input resistance at ``drive``;
      gain ``hv_gain`` with the output clipped to [hv_output_min_v,
      hv_output_max_v]; an output resistance that, with the actuator
      capacitance, gives its bandwidth (§2: ≈22 kHz into 330 nF), as a
      current I_lim·tanh(ΔV/(R·I_lim)) saturating at ±:func:`hv_current_limit`
      (the current and slew limits; smooth, so Newton always has a slope).
      Linear at the operating point, so .ac and .noise see the amplifier of
      before;
    * mechanics (Eqs. 12–15): a series R-L-C whose capacitor voltage is the
      displacement in µm (1 V = 1 µm): ω_p = 1/√(LC), 2ζ/ω_p = RC;
    * force sensor (Eqs. 19–20): V_f = S_f·[(ω_p/ω_z)²·K·V_a − ((ω_p/ω_z)² − 1)·d],
      i.e. F_s = F_a − k_a·d, as a source behind the sensor capacitance.

    Nodes: ``{prefix}ACT`` actuator voltage, ``{prefix}D`` displacement (µm),
    ``{prefix}VF`` force-sensor open-circuit voltage. ``effective``: a node
    whose voltage drives the mechanics and the actuator force in place of
    ``{prefix}ACT`` (the actuator's hysteresis and creep,
    :mod:`circuitgen.sim.nonlinear`, which writes that node).
    """
    p, fs = design.plant, design.force
    wp = 2 * math.pi * p.resonance_hz
    wz = 2 * math.pi * p.zero_hz
    k_um = p.dc_gain_m_per_v / p.hv_gain / UM      # µm per actuator volt
    r_hv = 1 / (2 * math.pi * p.hv_bandwidth_hz * p.actuator_capacitance_f)
    cm = 1e-6
    lm = 1 / (wp ** 2 * cm)
    rm = 2 * p.damping_ratio / (wp * cm)
    ratio = (wp / wz) ** 2
    sf = fs.sensitivity_v_per_m * UM               # V per µm
    act, dn, vf = f"{prefix}ACT", f"{prefix}D", f"{prefix}VF"
    a = effective or act
    i_lim = hv_current_limit(design)
    g = f"{p.hv_gain:.6g}*V({drive})"
    clip = f"min(max({g}, {p.hv_output_min_v:.6g}), {p.hv_output_max_v:.6g})"
    hv = [
        f"* plant: HV amplifier gain {p.hv_gain:g}, {p.hv_bandwidth_hz:g} Hz into "
        f"{p.actuator_capacitance_f * 1e9:g} nF; output {p.hv_output_min_v:g} V to "
        f"{p.hv_output_max_v:g} V, current {p.hv_current_limit_a:g} A, slew "
        f"{p.hv_slew_v_per_us:g} V/us (into the actuator alone: a current limit "
        f"of {i_lim:.4g} A in all)",
        *input_lines(design, drive, prefix),
        f"B{prefix}HV {prefix}hvo 0 V={clip}+{HV_CLIP_LEAK:g}*({g}-{clip})",
        f"B{prefix}HVI {prefix}hvo {act} I={i_lim:.6g}*tanh((V({prefix}hvo)-V({act}))"
        f"/{r_hv * i_lim:.6g})",
        f"R{prefix}HVDC {prefix}hvo {act} 1e9 noisy=0",
        f"C{prefix}ACT {act} 0 {p.actuator_capacitance_f:.6g}",
    ]
    if p.modes:
        return hv + _mode_lines(design, a, dn, vf, prefix, k_um, cm, sf)
    return hv + [
        f"* mechanics: {p.resonance_hz:g} Hz, damping ratio {p.damping_ratio:g}, "
        f"{k_um:.6g} um per actuator volt; V({dn}) is the displacement in um",
        f"E{prefix}F {prefix}f 0 {a} 0 {k_um:.6g}",
        f"R{prefix}M {prefix}f {prefix}m1 {rm:.6g} noisy=0",
        f"L{prefix}M {prefix}m1 {dn} {lm:.6g}",
        f"C{prefix}M {dn} 0 {cm:.6g}",
        f"* force sensor: zero at {p.zero_hz:g} Hz, {sf:.6g} V/um at DC",
        f"B{prefix}VF {vf} 0 V={sf * ratio * k_um:.8g}*V({a})-{sf * (ratio - 1):.8g}*V({dn})",
    ]


#: slope of the bench amplifier's output beyond its range, per unit of its
#: gain: never zero, so that Newton's iterates outside the range still see
#: the loop (0.1 V more for 100 V of excess demand)
HV_CLIP_LEAK = 1e-3


def hv_current_limit(design: Design) -> float:
    """The bench amplifier's output current limit into the actuator: its
    current limit, or its slew rate times the actuator capacitance if that
    is lower (into a capacitor alone dV/dt = I/C, so a slew limit is a
    current limit)."""
    p = design.plant
    return min(p.hv_current_limit_a, p.hv_slew_v_per_us * 1e6 * p.actuator_capacitance_f)


def input_lines(design: Design, drive: str = "DRIVE", prefix: str = "P",
                cable: bool = False) -> list[str]:
    """The load on DRIVE: the HV amplifier's input resistance, and with
    ``cable`` the 1 nF cable (in the board-alone decks, where the
    integrator's stability into it is measured; the loop transients leave
    its 50 ns pole with R_iso out, which would only slow their time steps)."""
    return [f"R{prefix}HVIN {drive} 0 {design.plant.hv_input_ohm:.6g} noisy=0"] + (
        [f"C{prefix}CABLE {drive} 0 {CABLE_F:.6g}"] if cable else [])


def _mode_lines(design: Design, a: str, dn: str, vf: str, prefix: str, k_um: float, cm: float,
               sf: float) -> list[str]:
    """Several modes: mode i a series R-L-C driven by share_i·K·V_a, its
    capacitor voltage the mode's displacement d_i (µm); d = Σ d_i and
    V_f = S_f·Σ [r_i·share_i·K·V_a − (r_i − 1)·d_i], r_i = (ω_p,i/ω_z,i)²:
    each mode's F_s = F_a − k_a·d_i, summed (collocated)."""
    lines = [f"* mechanics: {len(design.plant.all_modes())} modes, "
             f"{k_um:.6g} um per actuator volt in all; V({dn}) is the displacement in um"]
    direct, terms = 0.0, []
    for i, (fp, fz, zeta, share) in enumerate(design.plant.all_modes(), start=1):
        wp, wz = 2 * math.pi * fp, 2 * math.pi * fz
        r = (wp / wz) ** 2
        t = f"{prefix}{i}"
        lines += [f"* mode {i}: {fp:g} Hz, zero {fz:g} Hz, damping ratio {zeta:g}, "
                  f"share {share:g} of the DC gain",
                  f"E{prefix}F{i} {t}f 0 {a} 0 {k_um * share:.8g}",
                  f"R{prefix}M{i} {t}f {t}m1 {2 * zeta / (wp * cm):.6g} noisy=0",
                  f"L{prefix}M{i} {t}m1 {t}d {1 / (wp ** 2 * cm):.6g}",
                  f"C{prefix}M{i} {t}d 0 {cm:.6g}"]
        direct += sf * r * share * k_um
        terms.append(f"-{sf * (r - 1):.8g}*V({t}d)")
    lines += [f"B{prefix}D {dn} 0 V=" + "+".join(f"V({prefix}{i}d)" for i in
                                                  range(1, len(design.plant.all_modes()) + 1)),
              f"* force sensor: the modes' zeros, {sf:.6g} V/um at DC",
              f"B{prefix}VF {vf} 0 V={direct:.8g}*V({a})" + "".join(terms)]
    return lines


#: How a deck with an integrator in it finds its operating point: by ngspice's transient
#: operating point alone (``optran``: no Newton from zero, no gmin or source
#: stepping), 3 ms of start-up from rest in steps of 20 µs. Newton from
#: all-zero node voltages saturates the integrator (the op-amp's full open-
#: loop gain at DC) and the stepping that follows failed on every design,
#: ending on ngspice's default 10 µs transient or, with the DRIVE clamps,
#: on a latched point (DRIVE at its rail, 44 µm: the identified stage of
#: tests/test_identify.py), whose .ac is not the loop's. 3 ms from rest is
#: past the loop's start-up, every amplifier linear, as the transient decks'
#: start-ups show (``loop.op_headroom_v``, 1 ms); the .ac and .noise are
#: linearized there (the same to 3·10⁻⁷ as after 30 ms, on the reference and
#: the identified stage). The protection step (DRIVE open) uses it too.
TRANSIENT_OP = "optran 0 0 0 20u 3m 0"


def loop_deck(name: str, title: str, folder: Path, design: Design, ports: Sequence[str],
              analyses: Sequence[str], *, ref: str = "DC 0 AC 1", closed: bool = True,
              gauge_probe: bool = False, saves: Sequence[str] = (),
              plant: Sequence[str] | None = None, pos_load_ohm: float | None = None) -> Deck:
    """The channel closing the loop through the plant (``closed``), or the
    plant alone driven at DRIVE by the REF source with the bridge excited
    at its nominal voltage (open loop, the paper's 'amplifier input'
    measurements). ``gauge_probe`` puts a 1 V AC source VXG1 in series
    with gauge 1 (its transfer to the displacement). ``plant``: the plant's
    lines in place of :func:`plant_lines` (the nonlinear plant). ``pos_load_ohm``:
    a load on the POS monitor (closed loop: the loop's figures are measured with it)."""
    lines = _supplies(design)
    cs = sv(design.force.capacitance_f)
    if closed:
        lines += [f"VREF REF 0 {ref}", instance_line("1", ports)]
        if pos_load_ohm is not None:
            lines.append(f"RPOSLOAD POS 0 {pos_load_ohm:g} noisy=0")
    else:
        lines += [f"VREF DRIVE 0 {ref}", "RFS FSENSE 0 100Meg",
                  f"VEXC SGEXC 0 DC {sv(design.strain.excitation_v)}",
                  f"RDUM1 SGEXC SGPC {sv(design.strain.gauge_ohm)}",
                  f"RDUM2 SGNC 0 {sv(design.strain.gauge_ohm)}"]
    lines += plant_lines(design) if plant is None else list(plant)
    lines.append(f"CSENSE PVF FSENSE {cs}")
    g = gauge_lines(design, "PD")
    if gauge_probe:
        i = next(i for i, ln in enumerate(g) if ln.startswith("RGAUGE1 "))
        g[i] = g[i].replace("RGAUGE1 g1t g1", "RGAUGE1 g1t g1x")
        g.insert(i + 1, "VXG1 g1x g1 DC 0 AC 1")
    lines += g
    needs_op = closed and any(not a.lower().startswith(".tran") for a in analyses)
    return Deck(name, title, _files(folder), lines, list(analyses), list(saves),
                setup=[TRANSIENT_OP] if needs_op else [])


#: the rise (and fall) time of the input protection's step (s)
PROTECTION_RISE_S = 1e-6


#: the input protection's cases of :func:`protection_deck`: tag -> the sign of the step
PROTECTION_CASES = {"p": 1, "n": -1}


def protection_deck(name: str, title: str, folder: Path, design: Design, ports: Sequence[str],
                    analyses: Sequence[str], *, step_v: float, t_step: float,
                    nodes: Sequence[str] = (), rise_s: float = PROTECTION_RISE_S,
                    cases: Sequence[str] = tuple(PROTECTION_CASES), group: str = "") -> Deck:
    """The input protection's fault (issue 9): a channel per case of
    ``cases``, DRIVE open, its force sensor's source stepping by +``step_v``
    (``X fp``) or −``step_v`` (``X fn``) at ``t_step`` behind the sensor
    capacitance; a 0 V source ``VIF_p``/``VIF_n`` in series measures the
    current into FSENSE. ``nodes``: channel nodes whose voltages are kept
    (``x fp.<node>``)."""
    lines = _supplies(design)
    cs = sv(design.force.capacitance_f)
    saves = []
    for tag in cases:
        sign = PROTECTION_CASES[tag]
        s = f"_{tag}"
        lines += [f"VREF{s} REF{s} 0 DC 0",
                  f"VFS{s} fsrc{s} 0 PULSE(0 {sign * step_v:g} {t_step:g} {rise_s:g} "
                  f"{rise_s:g} 1 2)",
                  f"CSENSE{s} fsrc{s} fi{s} {cs}",
                  f"VIF{s} fi{s} FSENSE{s} DC 0"]
        lines += gauge_lines(design, "0", f"SGP{s}", f"SGN{s}", f"SGEXC{s}", tag=s)
        lines.append(instance_line(f"f{tag}", ports, suffix=s))
        saves += [f"v(fsense{s})", f"i(vif{s})"] + [f"v(xf{tag}.{n.lower()})" for n in nodes]
    # the operating point with DRIVE open: the integrators at their rails
    # (Newton, gmin and source stepping fail, as in the closed loop)
    return Deck(name, title, _files(folder), lines, list(analyses), saves,
                setup=[TRANSIENT_OP], group=group)


#: the open-gauge cases of :func:`fault_deck`: tag -> (what, the gauges open)
OPEN_GAUGE_CASES = {"n": ("nominal bridge", ()), "g1": ("gauge 1 open", (1,)),
                    "g2": ("gauge 2 open", (2,)), "gu": ("bridge cable unplugged", (1, 2))}


def fault_deck(name: str, title: str, folder: Path, design: Design, ports: Sequence[str],
               analyses: Sequence[str], cases: Sequence[str] = tuple(OPEN_GAUGE_CASES),
               group: str = "") -> Deck:
    """The open-gauge detection (issue 19, item 4): one channel per case of
    ``cases`` (OPEN_GAUGE_CASES' tags), DRIVE open, REF at 0, the
    displacement at 0, each with its open gauges 1 TΩ; saved: each case's
    FAULT (``fault_<tag>``)."""
    lines = _supplies(design)
    for tag in cases:
        _what, opened = OPEN_GAUGE_CASES[tag]
        s = f"_{tag}"
        g = gauge_lines(design, "0", f"SGP{s}", f"SGN{s}", f"SGEXC{s}", tag=s)
        for i in opened:            # RGAUGE<i>: the line's last field is its resistance
            k = next(j for j, ln in enumerate(g) if ln.startswith(f"RGAUGE{i}{s} "))
            g[k] = g[k].rsplit(" ", 1)[0] + " 1e12"
        lines += [f"VREF{s} REF{s} 0 DC 0", f"VFS{s} fsrc{s} 0 DC 0",
                  f"CSENSE{s} fsrc{s} FSENSE{s} {sv(design.force.capacitance_f)}", *g,
                  instance_line(tag, ports, suffix=s)]
        lines += input_lines(design, f"DRIVE{s}", f"P{tag}")
    saves = [f"v(fault_{tag})" for tag in cases]
    # the operating point with DRIVE open: the integrators at their rails
    return Deck(name, title, _files(folder), lines, list(analyses), saves, setup=[TRANSIENT_OP],
                group=group)


#: the force sensor's cases of :func:`force_open_deck`: tag -> (what, the
#: capacitance at FSENSE: the sensor's smallest, the longest cable's with
#: the sensor unplugged at its far end, none: unplugged at the connector)
FORCE_OPEN_CASES = {"c": "sensor connected, its capacitance at its smallest",
                    "e": "sensor unplugged at the far end of the longest cable",
                    "u": "sensor unplugged at the board's connector"}


def force_open_deck(name: str, title: str, folder: Path, design: Design, ports: Sequence[str],
                    analyses: Sequence[str], cases: Sequence[str] = ("c", "e"),
                    group: str = "") -> Deck:
    """The force sensor's presence detection (issue 19, item 4): one channel
    per case of ``cases`` (FORCE_OPEN_CASES' tags; verify runs the two worst, c
    and e: each oscillating instance sets every instance's time steps), DRIVE open, REF at 0, from rest (a
    transient: the detector is an oscillation); saved: each case's FAULT
    (``fault_<tag>``). The sensor's source is at 0 V behind
    ``force.capacitance_f`` × (1 − C_SENSOR_TOLERANCE) (case c), the cable
    FORCE_CABLE_MAX_M × FORCE_CABLE_F_PER_M from FSENSE to ground (e)."""
    lines = _supplies(design)
    c_min = design.force.capacitance_f * (1 - C_SENSOR_TOLERANCE)
    for tag in cases:
        s = f"_f{tag}"
        lines += [f"VREF{s} REF{s} 0 DC 0"]
        if tag == "c":
            lines += [f"VFS{s} fsrc{s} 0 DC 0", f"CSENSE{s} fsrc{s} FSENSE{s} {sv(c_min)}"]
        elif tag == "e":
            lines += [f"CCABLE{s} FSENSE{s} 0 "
                      f"{sv(FORCE_CABLE_MAX_M * FORCE_CABLE_F_PER_M)}"]
        lines += gauge_lines(design, "0", f"SGP{s}", f"SGN{s}", f"SGEXC{s}", tag=s)
        lines += [instance_line(f"f{tag}", ports, suffix=s),
                  *input_lines(design, f"DRIVE{s}", f"Pf{tag}")]
    saves = [f"v(fault_f{tag})" for tag in cases]
    return Deck(name, title, _files(folder), lines, list(analyses), saves, group=group)
