"""Input protection of FSENSE (issue 9): a ±40 V step of the sensor's source
behind its 30 nF in an independent ngspice bench (current, buffer input,
recovery against hand values), the protection resistors' noise against
4kTR, f_hp with the clamp's leakage against the hand formula, mutants that
verify must fail, and the issue's own Fig. 17 measurement before and after."""

import math
from pathlib import Path

import numpy as np
import pytest

from circuitgen.model.circuit import Circuit
from circuitgen.verify.faults import shorted, write_mutant
from circuitgen.core.constants import KT4
from circuitgen.io.spice import CHANNEL, subckt_text
from circuitgen.model.parts import INPUT_RATINGS, PARTS
from injection_bench import channel_bench

VT = 1.380649e-23 * 300.15 / 1.602176634e-19


def _parts(syn):
    c = syn.circuit
    return (c.by_role("force.rbias").value, c.by_role("force.rlimit").value,
            c.by_role("force.rpin").value, PARTS[c.by_role("force.clamp").part])


def _vf_diode(i, p):
    """The BAV199 junction's forward drop at current i: n·V_T·ln(1 + i/I_S) + i·r_s."""
    return p.n * VT * math.log1p(i / p.is_a) + i * p.rs_ohm


def _step_deck(out, design, v_step, analysis, channel=None):
    d = Path(out).resolve()
    vs = design.board.supply_v
    return "\n".join([
        f"* protection test: {v_step:g} V step behind the force sensor",
        f".include {d / 'models.lib'}",
        f".include {channel or d / 'channel.cir'}",
        f"VCC VCC 0 DC {vs:g}", f"VEE VEE 0 DC {-vs:g}", "VREF REF 0 DC 0",
        f"VS src 0 PWL(0 0 100u 0 101u {v_step:g})",
        f"CS src fa {design.force.capacitance_f:g}", "VI fa FSENSE DC 0",
        f"RG1 SGP 0 {design.strain.gauge_ohm:g}", f"RG2 SGEXC SGN {design.strain.gauge_ohm:g}",
        f"X1 REF FSENSE SGP SGN SGEXC DRIVE POS VCC VEE 0 SGP SGN FAULT {CHANNEL}",
        analysis, ".end", ""])


def _tran(ngspice, deck):
    return next(v for n, v in ngspice.run(deck) if n.startswith("tran"))


@pytest.fixture(scope="module")
def steps(ngspice, ref_build):
    out, syn = ref_build
    return {v: _tran(ngspice, _step_deck(out, syn.design, v, ".tran 1u 2.1m 0 2u"))
            for v in (40.0, -40.0)}


@pytest.mark.parametrize("v_step", [40.0, -40.0])
def test_fault_current_and_buffer_input(steps, ref_build, v_step):
    """Peak current through R_limit = (40 V − V_s − V_F)/R_limit within 2 %,
    with V_F the junction's drop at that current (solved by hand); the
    current into FSENSE ≤ 10 mA and at most that plus what the presence
    detector's C_inj takes during the 1 µs edge, C_inj·(40 V/1 µs + the
    OPA192's 20 V/µs);
    the buffer's +IN beyond the rail by less than the BAV199 data sheet's
    maximum V_F at 10 mA (1.0 V), its pin current through R_pin ≤ 10 mA
    (SBOS498), the BAV199's continuous 160 mA far off."""
    _, syn = ref_build
    vs = syn.design.board.supply_v
    rb, rl, rp, diode = _parts(syn)
    v = steps[v_step]
    i = np.real(v["i(vi)"] if "i(vi)" in v else v["vi#branch"])
    peak = float(np.max(np.abs(i)))
    i_rl = (np.real(v["fsense"]) - np.real(v["x1.fclamp"])) / rl
    peak_rl = float(np.max(np.abs(i_rl)))
    hand = 5e-3
    for _ in range(50):                       # I = (V − V_s − V_F(I))/R_limit
        hand = (abs(v_step) - vs - _vf_diode(hand, diode)) / rl
    c_inj = syn.circuit.value("fsd.cinj")
    assert peak <= 10e-3
    assert abs(peak_rl / hand - 1) < 0.02, (peak_rl, hand)
    assert hand * 0.98 < peak <= hand + c_inj * (abs(v_step) / 1e-6 + 20e6), (peak, hand)
    fin = np.real(v["x1.fin"])
    exc = float(max(np.max(fin) - vs, -vs - np.min(fin)))
    assert 0.5 < exc < 1.0                    # beyond 0.5 V: the pin current rule applies
    rating = INPUT_RATINGS["OPA140"]
    assert exc / rp <= rating.current_max_a / 10
    assert peak < diode.if_max_a / 10


def test_buffer_recovers_after_the_step(ngspice, ref_build):
    """After a +40 V step the node is held a diode drop over the rail (where
    the junction carries V/R_b), then decays with τ = R_b·C_s; the buffer
    follows its input again (|VF − V(fin)| < 1 mV) once that is inside its
    output swing: t = τ·ln(V_hold/(V_s − swing)), by hand within 20 %, and
    under 0.2 s. It stays following to the end (no latch)."""
    out, syn = ref_build
    d = syn.design
    vs = d.board.supply_v
    rb, rl, rp, diode = _parts(syn)
    v = _tran(ngspice, _step_deck(out, d, 40.0, ".tran 10u 0.3 0 0.5m"))
    t = np.real(v["time"])
    err = np.abs(np.real(v["x1.vf"]) - np.real(v["x1.fin"]))
    bad = np.where((err > 1e-3) & (t > 1e-4))[0]
    t_rec = float(t[bad[-1] + 1]) - 1e-4
    v_hold = vs + _vf_diode(vs / rb, diode)
    tau = rb * d.force.capacitance_f
    swing = PARTS[syn.circuit.by_role("force.amp").part].swing_v
    hand = tau * math.log(v_hold / (vs - swing))
    assert t_rec < 0.2
    assert abs(t_rec / hand - 1) < 0.2, (t_rec, hand)
    assert err[-1] < 1e-3 and bad[-1] + 1 < len(t) - 1


@pytest.mark.ngspice
def test_protection_resistor_noise_is_4ktr(ngspice, ref_build):
    """ngspice .noise at VF: each protection resistor's own contribution is
    √(4kT·R) (it sits in series with the buffer's input, unity to VF)
    within 1 % at 10 Hz–1 kHz."""
    out, syn = ref_build
    deck = channel_bench(out, syn.design, analyses=[".noise v(x1.vf) VFS dec 10 10 1k 1"])
    sp = next(v for n, v in ngspice.run(deck) if "onoise_spectrum" in v)
    for role in ("force.rlimit", "force.rpin"):
        c = syn.circuit.by_role(role)
        dens = np.real(sp[f"onoise_r.x1.{c.ref.lower()}"])
        expect = math.sqrt(KT4 * c.value)
        assert np.max(np.abs(dens / expect - 1)) < 0.01, (role, dens[:3], expect)


@pytest.mark.ngspice
def test_f_hp_with_the_clamp_leakage(ngspice, ref_build):
    """The −3 dB corner of V(fin)/V(source) in ngspice .ac against
    1/(2π R_eff C_s), R_eff = R_b ∥ (R_leak/2 + R_limit), R_leak = V_R/I_R,typ
    of the data sheet (75 V / 3 pA), within 0.3 %; synth's f_hp is that."""
    out, syn = ref_build
    d = syn.design
    rb, rl, rp, diode = _parts(syn)
    deck = channel_bench(out, d, force_ac=1.0, analyses=[".ac dec 400 0.005 1"])
    v = next(v for n, v in ngspice.run(deck) if n.startswith("ac"))
    f = np.real(v["frequency"])
    h = np.abs(v["x1.fin"] / v["fsrc"])
    fc = float(np.exp(np.interp(1 / math.sqrt(2), h, np.log(f))))
    leak = 75.0 / 3e-12 / 2 + rl
    r_eff = rb * leak / (rb + leak)
    hand = 1 / (2 * math.pi * r_eff * d.force.capacitance_f)
    assert abs(fc / hand - 1) < 3e-3, (fc, hand)
    assert syn.realized["f_hp"]["realized"] == pytest.approx(hand, rel=1e-9)


def _without_protection(ckt):
    """The board before issue 9: the buffer's +IN on FSENSE, no R_limit,
    clamp or R_pin."""
    amp = ckt.by_role("force.amp")
    comps = [c for c in ckt.components
             if c.role not in ("force.rlimit", "force.clamp", "force.rpin")]
    ckt = Circuit(ckt.name, ckt.ports, comps)
    return ckt.replaced(amp.ref, nodes=("FSENSE",) + tuple(amp.nodes[1:]))


@pytest.mark.ngspice
def test_mutants_fail_the_protection_checks(ref_build, tmp_path):
    """R_limit shorted: the fault current is far over 10 mA; the clamp
    removed (its role is no key role, the board reads back): the +IN goes
    far beyond the rails; both fail the protection checks on their own
    protection-step deck, by id (their full verify: scripts/fault_campaign.py)."""
    from circuitgen.io.readback import read_build
    from circuitgen.sim.simulate import simulate
    from circuitgen.verify.checks import VerifyResult
    from circuitgen.verify.protection import protection_checks

    def verify(folder):
        board = read_build(folder)
        res = VerifyResult()
        protection_checks(board, simulate(board, only={"protection_step"}), res)
        return res

    out, syn = ref_build
    rl = syn.circuit.by_role("force.rlimit").ref
    cl = syn.circuit.by_role("force.clamp").ref
    m1 = write_mutant(out, tmp_path / "short", "R_limit shorted", lambda k: shorted(k, rl))
    m2 = write_mutant(out, tmp_path / "noclamp", "clamp removed",
                      lambda k: Circuit(k.name, k.ports, [c for c in k.components
                                                          if c.ref != cl]))
    r1 = verify(m1)
    assert r1["protection.fault_current_a"].status == "FAIL"
    assert r1["protection.fault_current_a"].value > 0.1
    r2 = verify(m2)
    assert r2["protection.fault_input_v"].status == "FAIL"
    assert r2["protection.fault_input_v"].value > 20.0   # ≈ 40 − 15 V on the pin


def test_each_case_of_a_bench_is_a_deck_of_its_own(ref_build):
    """The protection step's two channels, the open-gauge detection's four
    cases and the force sensor's two each run in a deck of their own, one
    channel instance each (in one deck the channels share one Newton system:
    with the vendor-style test models the two protection channels took 248 s
    together, 7.3 + 7.9 s apart, docs/models.md), the deck's bench named by
    its group, which ``simulate(only=...)`` selects."""
    from circuitgen.io.readback import read_build
    from circuitgen.sim.verification_decks import build_decks
    out, _ = ref_build
    decks, _ = build_decks(read_build(out))
    groups: dict[str, list[str]] = {}
    for dk in decks:
        groups.setdefault(dk.bench, []).append(dk.name)
    assert groups["protection_step"] == ["protection_step_p", "protection_step_n"]
    assert groups["fault_open"] == [f"fault_open_{t}" for t in ("n", "g1", "g2", "gu")]
    assert groups["fault_force"] == ["fault_force_c", "fault_force_e"]
    for dk in decks:
        if dk.group:
            text = dk.text()
            assert text.count(" circuitgen_channel\n") == 1, dk.name
            assert dk.name.startswith(dk.group + "_")
        else:
            assert dk.bench == dk.name
    assert len({dk.name for dk in decks}) == len(decks)


def _fig17_deck(out, design, channel):
    """The open-loop 196 V step of Fig. 17 on the stage's own plant (linear),
    the force sensor on the board's FSENSE, DRIVE of the board left open."""
    from circuitgen.sim.benches import gauge_lines, plant_lines
    d = Path(out).resolve()
    vs = design.board.supply_v
    step = 196.0 / design.plant.hv_gain
    lines = ["* Fig. 17 step, open loop", f".include {d / 'models.lib'}", f".include {channel}",
             f"VCC VCC 0 DC {vs:g}", f"VEE VEE 0 DC {-vs:g}", "VREF REF 0 DC 0",
             f"VDRV HVIN 0 PWL(0 0 1m 0 1.001m {step:g})"]
    lines += plant_lines(design, drive="HVIN")
    lines += [f"CSENSE PVF FSENSE {design.force.capacitance_f:g}"]
    lines += gauge_lines(design, "PD")
    lines += [f"X1 REF FSENSE SGP SGN SGEXC DRIVE_OPEN POS VCC VEE 0 SGPC SGNC FAULT {CHANNEL}",
              # 3 ms after the step: the +IN's peaks are 0.2 and 0.39 ms after it
              # (the first swings of the stage's ring), the same to the last digit
              # as over 19 ms
              ".tran 2u 4m 0 5u", ".end", ""]
    return "\n".join(lines)


@pytest.mark.ngspice
def test_fig17_step_before_and_after(ngspice, ref_build, tmp_path):
    """The issue's measurement: the open-loop 196 V step puts the unprotected
    buffer's +IN (FSENSE) more than 0.5 V beyond the rail (the issue: +25 V /
    −12 V; this linear plant: ≈ +15.5 V / −6.2 V), with nothing to limit
    its current; with the protection the +IN stays within the BAV199's
    1.0 V (max V_F at 10 mA) of the rails and its current through R_pin is
    bounded far under 10 mA."""
    import dataclasses
    out, syn = ref_build
    # the issue measured with an amplifier that delivered the step's 8.4 A: the
    # PD200-class pulse rating is 10 A (../shared/FACTS.md), the default
    # hv_current_limit_a its 0.9 A RMS, which slows the step to ≈ 70 µs
    d = dataclasses.replace(syn.design, plant=dataclasses.replace(
        syn.design.plant, hv_current_limit_a=10.0))
    vs = d.board.supply_v
    old = tmp_path / "channel_unprotected.cir"
    old.write_text(subckt_text(_without_protection(syn.circuit)), encoding="utf-8")
    before = _tran(ngspice, _fig17_deck(out, d, old))
    after = _tran(ngspice, _fig17_deck(out, d, Path(out).resolve() / "channel.cir"))
    fs0 = np.real(before["fsense"])
    assert fs0.max() > vs + 0.5                      # the problem of the issue
    fin = np.real(after["x1.fin"])
    assert fin.max() < vs + 1.0 and fin.min() > -vs - 1.0
    rp = syn.circuit.by_role("force.rpin").value
    assert max(fin.max() - vs, -vs - fin.min(), 0) / rp < 1e-3
    print(f"Fig. 17 step: before FSENSE {fs0.max():.3g} / {fs0.min():.3g} V (= buffer +IN); "
          f"after FSENSE {np.real(after['fsense']).max():.3g} / "
          f"{np.real(after['fsense']).min():.3g} V, +IN {fin.max():.3g} / {fin.min():.3g} V")

