"""ngspice macro-models written from the datasheet figures of parts.py.

Op-amp core (one subcircuit per part, numbers computed here, no params):

* input voltage noise: the thermal noise of a resistor R_en = e_n²/4kT,
  with a DC current through it so that its flicker noise (model kf, af = 2)
  meets the white noise at the 1/f corner; a noiseless source removes the
  DC it causes; an E source puts the noise in series with +IN;
* input current noise: a resistor's thermal noise drives a G source from
  each input to ground;
* one gain node: a tanh-limited transconductance (small-signal gm, maximum
  current SR·C) into R‖C gives A_ol, the dominant pole GBW/A_ol and the
  slew rate; a clamp current holds the node inside the output swing;
* an output buffer with the open-loop output resistance.

Only the noise resistors make noise in ``.noise``; every other resistor is
``noisy=0``. Native elements only (no XSPICE), so ``.noise`` is right in
ngspice 39.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from circuitgen.core.constants import KT4, VT
from circuitgen.io.vendor_models import TERMINALS, vendor_text
from circuitgen.model.design import Design, ModelFile
from circuitgen.model.design import placed_parts
from circuitgen.model.parts import DiodePair, InAmp, OpAmp, Part, Reference

__all__ = ["NOISELESS", "opamp_model", "inamp_model", "reference_model", "diode_pair_model", "library",
           "models_text", "vendor_model"]

_R_GAIN = 1e6          # gain-node resistance, Ω
_I_NOISE = 1e-3        # DC current through the voltage-noise resistor, A
_R_INOISE = 1e3        # current-noise generator resistance, Ω
_G_CLAMP = 100.0       # swing clamp conductance, S

#: ``noise=False``: the macro-models without their noise generators, for
#: decks that run no ``.noise`` (Monte Carlo's). At DC and in ``.ac`` the
#: generators are inert (their DC currents are taken back out by their
#: noiseless sources, no AC source drives them), so every node voltage and
#: transfer function is the same, with fewer circuit equations. The
#: library's header says which it is.
NOISELESS = "* without the noise generators (for decks without .noise)"


def _g(x: float) -> str:
    return f"{x:.6g}"


def _core(name: str, *, aol: float, gbw: float, sr: float, swing: float, en: float, fnc: float,
          i_n: float, rout: float, comment: str, i_fnc: float = 0.0,
          noise: bool = True) -> list[str]:
    gm = aol / _R_GAIN
    c1 = gm / (2 * math.pi * gbw)
    imax = sr * c1
    ren = en ** 2 / KT4
    kf = KT4 * fnc / (ren * _I_NOISE ** 2)
    head = [f"* {comment}", f".subckt {name} inp inn out vcc vee"]
    if not noise:
        # the same circuit without its noise generators (NOISELESS)
        return head + _gain_lines(name, gm=gm, imax=imax, c1=c1, swing=swing, rout=rout,
                                  aol=aol, gbw=gbw, sr=sr, inp="inp")
    lines = [*head,
             f"* input voltage noise {en * 1e9:.3g} nV/rtHz white, 1/f corner {fnc:g} Hz",
             f"Inz_en 0 nv DC {_g(_I_NOISE)}",
             f"Rnoise_en nv 0 rnz_{name} r={_g(ren)}",
             f".model rnz_{name} R (kf={_g(kf)} af=2)",
             f"Vnz_dc nref 0 DC {_g(ren * _I_NOISE)}",
             "Enz inp_i inp nv nref 1"]
    if i_n > 0 and i_fnc <= 0:
        gn = i_n / math.sqrt(KT4 * _R_INOISE)
        lines += [f"* input current noise {i_n * 1e15:.3g} fA/rtHz at each input",
                  f"Rnoise_inp np 0 {_g(_R_INOISE)}",
                  f"Gnz_inp inp 0 np 0 {_g(gn)}",
                  f"Rnoise_inn nn 0 {_g(_R_INOISE)}",
                  f"Gnz_inn inn 0 nn 0 {_g(gn)}"]
    elif i_n > 0:
        # as the voltage noise: a DC current through each generator resistor
        # gives it flicker noise meeting its thermal noise at i_fnc; a
        # noiseless source takes the DC back out of the G source's control
        gn = i_n / math.sqrt(KT4 * _R_INOISE)
        kfi = KT4 * i_fnc / (_R_INOISE * _I_NOISE ** 2)
        lines += [f"* input current noise {i_n * 1e15:.3g} fA/rtHz white at each input, "
                  f"1/f corner {i_fnc:g} Hz",
                  f".model rnzi_{name} R (kf={_g(kfi)} af=2)",
                  f"Vnzi_dc niref 0 DC {_g(_R_INOISE * _I_NOISE)}"]
        for pin, node in (("inp", "np"), ("inn", "nn")):
            lines += [f"Inzi_{pin} 0 {node} DC {_g(_I_NOISE)}",
                      f"Rnoise_{pin} {node} 0 rnzi_{name} r={_g(_R_INOISE)}",
                      f"Gnz_{pin} {pin} 0 {node} niref {_g(gn)}"]
    return lines + _gain_lines(name, gm=gm, imax=imax, c1=c1, swing=swing, rout=rout,
                               aol=aol, gbw=gbw, sr=sr, inp="inp_i")


def _gain_lines(name: str, *, gm: float, imax: float, c1: float, swing: float, rout: float,
                aol: float, gbw: float, sr: float, inp: str) -> list[str]:
    """The core's gain node, swing clamp and output, from its input ``inp``
    (+IN behind the voltage-noise source, or +IN itself)."""
    return [f"* gain node: Aol {20 * math.log10(aol):.4g} dB, GBW {gbw / 1e6:g} MHz, "
            f"SR {sr / 1e6:g} V/us",
            f"Rdiff {inp} inn 1e12 noisy=0",
            f"Bgm 0 n1 I={_g(imax)}*tanh({_g(gm / imax)}*(V({inp})-V(inn)))",
            f"R1 n1 0 {_g(_R_GAIN)} noisy=0",
            f"C1 n1 0 {_g(c1)}",
            f"* output swing to within {swing:g} V of each rail",
            f"Bclamp n1 0 I={_g(_G_CLAMP)}*(uramp(V(n1)-V(vcc)+{_g(swing)})"
            f"-uramp(V(vee)+{_g(swing)}-V(n1)))",
            "Eout no 0 n1 0 1",
            f"Rout no out {_g(rout)} noisy=0",
            f".ends {name}", ""]


def opamp_model(p: OpAmp, noise: bool = True) -> list[str]:
    """The lines of an op-amp's macro-model subcircuit ``<name> inp inn out vcc vee``
    (``noise`` False: without its noise generators, :data:`NOISELESS`)."""
    return _core(p.name, aol=10 ** (p.aol_db / 20), gbw=p.gbw_hz, sr=p.slew_v_per_s,
                 swing=p.swing_v, en=p.en_white_v, fnc=p.fnc_hz, i_n=p.in_white_a,
                 i_fnc=p.in_fnc_hz, rout=p.rout_ohm, noise=noise,
                 comment=f"{p.name} ({p.maker}): {p.kind}. {p.datasheet}")


def inamp_model(p: InAmp, noise: bool = True) -> list[str]:
    """Three-op-amp structure: two input amplifiers whose internal feedback
    resistors (gain_k/2 each) and the external RG set G = 1 + gain_k/RG, and a
    unity difference amplifier. The input amplifiers' GBW is G·BW at G = 100,
    which gives the datasheet bandwidth at high gain; each carries e_n/√2 so
    the pair is e_n referred to input; the difference amplifier (noise gain 2)
    carries e_n,out/2."""
    rf = p.gain_k_ohm / 2
    lines: list[str] = []
    lines += _core(f"{p.name}_in", aol=1e6, gbw=100 * p.bw_hz_g100, sr=p.slew_v_per_s,
                   swing=p.swing_v, en=p.en_in_white_v / math.sqrt(2), fnc=p.fnc_hz,
                   i_n=p.in_white_a, i_fnc=p.in_fnc_hz, rout=1.0, noise=noise,
                   comment=f"{p.name} input amplifier")
    lines += _core(f"{p.name}_out", aol=1e6, gbw=2 * p.bw_hz_g1, sr=p.slew_v_per_s,
                   swing=p.swing_v, en=p.en_out_v / 2, fnc=p.fnc_hz, i_n=0.0,
                   rout=1.0, noise=noise, comment=f"{p.name} difference amplifier")
    lines += [f"* {p.name} ({p.maker}): {p.kind}. {p.datasheet}",
              f".subckt {p.name} inp inn rg1 rg2 ref out vcc vee",
              f"Xa1 inp rg1 o1 vcc vee {p.name}_in",
              f"Xa2 inn rg2 o2 vcc vee {p.name}_in",
              f"Rf1 o1 rg1 {_g(rf)} noisy=0",
              f"Rf2 o2 rg2 {_g(rf)} noisy=0",
              "Rd1 o2 dm 10k noisy=0",
              "Rd2 dm out 10k noisy=0",
              "Rd3 o1 dp 10k noisy=0",
              "Rd4 dp ref 10k noisy=0",
              f"Xa3 dp dm out vcc vee {p.name}_out",
              f".ends {p.name}", ""]
    return lines


def reference_model(p: Reference, noise: bool = True) -> list[str]:
    """Regulator (an ideal source within the dropout) with two white noise
    sources referred to the output: the bandgap's (en_bg_v) through the
    internal R_NR to the TRIM/NR pin, where an external capacitor low-passes
    it, and the output amplifier's (en_amp_v), after the pin. Without a
    capacitor at TRIM/NR the output noise is en_v (parts.Reference).

    The pin carries the bandgap's noise only: its DC level (a bandgap
    voltage in the part) and a trim network at it are not modelled, so an
    NR capacitor does not have to charge through R_NR before the operating
    point holds (ngspice's transient operating point lasts microseconds)."""
    r_bg = p.en_bg_v ** 2 / KT4
    r_amp = p.en_amp_v ** 2 / KT4
    head = [f"* {p.name} ({p.maker}): {p.kind}. {p.datasheet}",
            f".subckt {p.name} vin out gnd nr",
            f"Breg bg gnd V=min({_g(p.vout_v)}, max(V(vin,gnd)-{_g(p.dropout_v)}, 0))"]
    if not noise:               # NOISELESS: R_NR to ground, the output at the pin's sum
        return [*head, f"Rnr gnd nr {_g(p.r_nr_ohm)} noisy=0", "Enr nb bg nr gnd 1",
                "Rout nb out 0.05 noisy=0", f".ends {p.name}", ""]
    return [*head,
            f"* bandgap noise {p.en_bg_v * 1e6:.3g} uV/rtHz (white) through R_NR to TRIM/NR",
            f"Rnoise_bg nbg gnd {_g(r_bg)}",
            "Ebg nrs gnd nbg gnd 1",
            f"Rnr nrs nr {_g(p.r_nr_ohm)} noisy=0",
            "Enr nb bg nr gnd 1",
            f"* output amplifier noise {p.en_amp_v * 1e6:.3g} uV/rtHz (white)",
            f"Rnoise_amp namp gnd {_g(r_amp)}",
            "Enz no nb namp gnd 1",
            "Rout no out 0.05 noisy=0",
            f".ends {p.name}", ""]


#: forward voltage above which a B-source junction continues as a straight
#: line (its slope there): e^(V/nV_T) stays finite in Newton's steps
_V_JUNCTION_MAX = 1.1


def _junction(name: str, a: str, c: str, p: DiodePair) -> list[str]:
    """A junction a → c as a B current source (is, n) with its series
    resistance and zero-bias capacitance; returns lines."""
    nvt = p.n * VT
    vm = _V_JUNCTION_MAX
    i = name.lower()
    v = f"V({a},{i}j)"
    return [f"B{name} {a} {i}j I={_g(p.is_a)}*(exp(min({v},{vm:g})/{nvt:.6g})-1)"
            f"+{_g(p.is_a / nvt * math.exp(vm / nvt))}*max({v}-{vm:g},0)",
            f"R{name}s {i}j {c} {_g(p.rs_ohm)} noisy=0",
            f"C{name} {a} {c} {_g(p.cj0_f)}"]


def diode_pair_model(p: DiodePair) -> list[str]:
    """Two junctions in series, each with its leakage resistance (the
    typical reverse current at ``ir_at_v``; its thermal noise stands for the
    leakage's noise). Each junction is a B current source
    i = I_S(e^(V/nV_T) − 1), not a D element: ngspice adds gmin across a
    D element, and where a deck's operating point fails and ends in gmin or
    source stepping (some loop decks do), the gmin left over (≈ 10 µS)
    shunted the clamped node in the .ac and .noise that follow. A B source
    has no gmin and no shot noise (the budget's clamp noise is beside the
    bias resistor's, far below it). Breakdown (``bv_v``) is not modelled:
    the rails put at most 2·V_s on a diode, under ``vr_max_v``."""
    lines = [f"* {p.name} ({p.maker}): {p.kind}. {p.datasheet}",
             f".subckt {p.name} a k ca"]
    lines += _junction("D1", "a", "ca", p) + _junction("D2", "ca", "k", p)
    lines += [f"Rleak1 a ca {_g(p.r_leak_ohm)}",
              f"Rleak2 ca k {_g(p.r_leak_ohm)}",
              f".ends {p.name}", ""]
    return lines


def library(parts: Sequence[Part], noise: bool = True) -> str:
    """Text of the model library for the given part objects (``noise``
    False: :data:`NOISELESS`)."""
    lines = ["* circuitgen model library: macro-models from datasheet figures",
             "* (see circuitgen/parts.py for each figure and its source).",
             "* Written for ngspice 39; native elements only.",
             *([] if noise else [NOISELESS]), ""]
    for p in parts:
        if isinstance(p, OpAmp):
            lines += opamp_model(p, noise)
        elif isinstance(p, InAmp):
            lines += inamp_model(p, noise)
        elif isinstance(p, Reference):
            lines += reference_model(p, noise)
        elif isinstance(p, DiodePair):
            lines += diode_pair_model(p)
    return "\n".join(lines)


def vendor_model(m: ModelFile, taken: Sequence[str] = ()) -> list[str]:
    """A vendor's model for part ``m.part``: a wrapper subcircuit with
    circuitgen's terminals (io.vendor_models.TERMINALS) around the vendor's
    subcircuit, whose terminals ``m.pins`` names, then the vendor file's
    text as it is (its ``.end`` left out). A vendor subcircuit named like a
    subcircuit of ``taken`` (the wrapper's own name, another part's) is
    renamed ``<name>_vendor`` in its ``.subckt``/``.ends`` lines."""
    ours = TERMINALS[m.part]
    text = vendor_text(m)
    clash = {t.lower() for t in (m.part, *taken)}
    sub = m.subckt
    body: list[str] = []
    for raw in text.splitlines():
        tok = raw.split()
        low = [t.lower() for t in tok]
        if low[:1] == [".end"]:
            continue
        if low[:1] in ([".subckt"], [".ends"]) and len(tok) > 1 and low[1] in clash:
            raw = raw.replace(tok[1], f"{tok[1]}_vendor", 1)
            if low[1] == m.subckt.lower():
                sub = f"{tok[1]}_vendor"
        body.append(raw.rstrip())
    head = [f"* {m.part}: the vendor model {m.file} (sha256 {m.sha256}), subcircuit {m.subckt}",
            f"* terminals {' '.join(m.pins)}, through a wrapper in circuitgen's order"
            + (f"; needs ngspice's 'set ngbehavior={m.ngbehavior}' (.spiceinit)"
               if m.ngbehavior else ""),
            f".subckt {m.part} {' '.join(ours)}",
            f"Xvendor {' '.join(m.pins)} {sub}",
            f".ends {m.part}",
            f"* ---- {m.file} ----"]
    return head + body + [f"* ---- end of {m.file} ----", ""]


def models_text(d: Design, noise: bool = True) -> str:
    """models.lib of a design: the model of every part it places, a vendor's
    where the design file's ``[models]`` gives one (a wrapper around it).
    ``noise`` False: circuitgen's own models :data:`NOISELESS` (a vendor's
    as it is)."""
    placed = placed_parts(d)
    vendor = {m.part: m for m in d.models}
    text = library([p for p in placed if p.name not in vendor], noise)
    names = [p.name for p in placed]
    for p in placed:
        if p.name in vendor:
            text += "\n" + "\n".join(vendor_model(vendor[p.name], names))
    return text
