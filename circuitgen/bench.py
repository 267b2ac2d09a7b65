"""Testbenches: the generated channel inside a stimulus, as netlist text.

A bench includes the real files of a build folder (``models.lib`` and
``channel.cir``) by absolute path, so what is simulated is exactly what was
written. The sensors are modelled as the paper describes them:

* force sensor: a voltage source behind its capacitance C (Fig. 7), or an
  ideal voltage straight on FSENSE (``force='direct'``) to see the board
  alone;
* strain gauges: two 350 Ω resistors (noisy, as the sensor's thermal noise)
  each in series with a voltage source that stands for its change of
  resistance; the differential bridge signal is V(SGP) − V(SGN).
"""

from pathlib import Path

from .netlist import CHANNEL, CHANNEL_FILE, MODELS_FILE
from .units import spice_value as sv

__all__ = ["channel_bench"]


def channel_bench(build_dir, design, *, ref_ac=0.0, force="sensor", force_ac=0.0,
                  strain_ac=0.0, analyses=(), title="circuitgen bench",
                  channel_file=None):
    """Text of a deck with one channel, its supplies, sensors and stimuli.

    ``force``: 'sensor' (source behind the sensor capacitance) or 'direct'.
    ``strain_ac``: AC magnitude of the bridge's differential signal (V).
    ``analyses``: lines such as '.ac dec 20 0.01 100k'.
    """
    d = Path(build_dir).resolve()
    ch = Path(channel_file).resolve() if channel_file else d / CHANNEL_FILE
    v = design.board.supply_v
    rg = design.strain.gauge_ohm
    cs = design.force.capacitance_f
    lines = [f"* {title}",
             f".include {d / MODELS_FILE}",
             f".include {ch}",
             f"VCC VCC 0 DC {sv(v)}",
             f"VEE VEE 0 DC {sv(-v)}",
             f"VREF REF 0 DC 0 AC {ref_ac:g}"]
    if force == "direct":
        lines.append(f"VFS FSENSE 0 DC 0 AC {force_ac:g}")
    else:
        lines += [f"VFS fsrc 0 DC 0 AC {force_ac:g}",
                  f"CSENSE fsrc FSENSE {sv(cs)}"]
    # each gauge's series source moves its bridge node by half its value
    lines += [f"RGAUGE1 SGP g1 {sv(rg)}",
              f"VGAUGE1 g1 0 DC 0 AC {strain_ac:g}",
              f"RGAUGE2 SGEXC g2 {sv(rg)}",
              f"VGAUGE2 g2 SGN DC 0 AC {strain_ac:g}",
              f"X1 REF FSENSE SGP SGN SGEXC DRIVE POS VCC VEE {CHANNEL}"]
    lines += list(analyses)
    lines += [".end", ""]
    return "\n".join(lines)


def plant_lines(design, drive="DRIVE", prefix="P"):
    """The stage, its sensors and the HV amplifier as native elements.

    * HV amplifier: gain ``hv_gain`` and an output resistance that, with the
      actuator capacitance, gives its bandwidth (§2: ≈22 kHz into 330 nF);
    * mechanics (Eqs. 12–15): a series R-L-C whose capacitor voltage is the
      displacement in µm (1 V = 1 µm): ω_p = 1/√(LC), 2ζ/ω_p = RC;
    * force sensor (Eqs. 19–20): V_f = S_f·[(ω_p/ω_z)²·K·V_a − ((ω_p/ω_z)² − 1)·d],
      i.e. F_s = F_a − k_a·d, as a source behind the sensor capacitance;
    * gauges (Eq. 6): each 350 Ω gauge in series with a source of
      (S_s/A_v)·d, so V(SGP) − V(SGN) = (S_s/A_v)·d.

    Nodes: ``{prefix}ACT`` actuator voltage, ``{prefix}D`` displacement (µm),
    ``{prefix}VF`` force-sensor open-circuit voltage.
    """
    import math
    p, fs, st = design.plant, design.force, design.strain
    wp = 2 * math.pi * p.resonance_hz
    wz = 2 * math.pi * p.zero_hz
    k_um = p.dc_gain_m_per_v / p.hv_gain * 1e6      # µm per actuator volt
    r_hv = 1 / (2 * math.pi * p.hv_bandwidth_hz * p.actuator_capacitance_f)
    cm = 1e-6
    lm = 1 / (wp ** 2 * cm)
    rm = 2 * p.damping_ratio / (wp * cm)
    ratio = (wp / wz) ** 2
    sf = fs.sensitivity_v_per_m * 1e-6               # V per µm
    ss = st.sensitivity_v_per_m / st.amp_gain * 1e-6  # bridge V per µm
    a, dn, vf = f"{prefix}ACT", f"{prefix}D", f"{prefix}VF"
    return [
        f"* plant: HV amplifier gain {p.hv_gain:g}, {p.hv_bandwidth_hz:g} Hz into "
        f"{p.actuator_capacitance_f * 1e9:g} nF",
        f"E{prefix}HV {prefix}hvo 0 {drive} 0 {p.hv_gain:.6g}",
        f"R{prefix}HV {prefix}hvo {a} {r_hv:.6g} noisy=0",
        f"C{prefix}ACT {a} 0 {p.actuator_capacitance_f:.6g}",
        f"* mechanics: {p.resonance_hz:g} Hz, damping ratio {p.damping_ratio:g}, "
        f"{k_um:.6g} um per actuator volt; V({dn}) is the displacement in um",
        f"E{prefix}F {prefix}f 0 {a} 0 {k_um:.6g}",
        f"R{prefix}M {prefix}f {prefix}m1 {rm:.6g} noisy=0",
        f"L{prefix}M {prefix}m1 {dn} {lm:.6g}",
        f"C{prefix}M {dn} 0 {cm:.6g}",
        f"* force sensor: zero at {p.zero_hz:g} Hz, {sf:.6g} V/um at DC",
        f"B{prefix}VF {vf} 0 V={sf * ratio * k_um:.8g}*V({a})-{sf * (ratio - 1):.8g}*V({dn})",
        f"* strain gauges: {ss:.6g} V/um across the bridge",
        f"E{prefix}G1 {prefix}g1 0 {dn} 0 {ss:.8g}",
        f"E{prefix}G2 {prefix}g2 SGN {dn} 0 {ss:.8g}",
    ]


def loop_bench(build_dir, design, *, ref="DC 0 AC 1", analyses=(), closed=True,
               title="circuitgen closed-loop bench"):
    """One channel closing the loop through the plant (``closed=True``), or
    the plant alone driven at DRIVE by the REF source (open loop, the
    paper's 'amplifier input' measurements). The gauges are the real 350 Ω
    resistors, the force sensor its capacitance."""
    d = Path(build_dir).resolve()
    v = design.board.supply_v
    rg = sv(design.strain.gauge_ohm)
    lines = [f"* {title}", f".include {d / MODELS_FILE}", f".include {d / CHANNEL_FILE}",
             f"VCC VCC 0 DC {sv(v)}", f"VEE VEE 0 DC {sv(-v)}"]
    if closed:
        lines += [f"VREF REF 0 {ref}",
                  f"X1 REF FSENSE SGP SGN SGEXC DRIVE POS VCC VEE {CHANNEL}"]
        lines += plant_lines(design)
        lines += [f"CSENSE PVF FSENSE {sv(design.force.capacitance_f)}",
                  f"RGAUGE1 SGP Pg1 {rg}", f"RGAUGE2 SGEXC Pg2 {rg}"]
    else:
        lines += [f"VREF DRIVE 0 {ref}"]
        lines += plant_lines(design)
        lines += [f"CSENSE PVF FSENSE {sv(design.force.capacitance_f)}",
                  "RFS FSENSE 0 100Meg",
                  "VEXC SGEXC 0 DC 5", f"RGAUGE1 SGP Pg1 {rg}", f"RGAUGE2 SGEXC Pg2 {rg}",
                  f"RDUM1 SGEXC SGP {rg}", f"RDUM2 SGN 0 {rg}"]
    lines += list(analyses) + [".end", ""]
    return "\n".join(lines)
