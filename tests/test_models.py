"""The macro-models of models.lib against the datasheet figures they are
written from (parts.py): A_ol, GBW, slew rate and swing in .ac/.tran, voltage
noise with its 1/f corner and current noise in .noise."""

import math

import numpy as np
import pytest

from circuitgen.core.constants import KT4
from circuitgen.emit.models import library
from circuitgen.model.parts import PARTS

OPAMPS = ["OPA140", "OPA192"]


def _deck(name, body, analyses):
    return "\n".join([f"* {name} model test", library([PARTS[name]]),
                      "VCC vcc 0 DC 15", "VEE vee 0 DC -15", *body, *analyses, ".end", ""])


@pytest.mark.ngspice
@pytest.mark.parametrize("name", OPAMPS)
def test_open_loop_gain_and_gbw(ngspice, name):
    p = PARTS[name]
    # open loop, DC held at zero by a huge feedback resistor and capacitor
    deck = _deck(name, ["VIN in 0 DC 0 AC 1", "RF out m 1e9 noisy=0", "CF m 0 1", "RM m 0 1e12 noisy=0",
                        f"XU in m out vcc vee {name}"], [".ac dec 20 0.01 100Meg"])
    v = next(v for n, v in ngspice.run(deck) if n.startswith("ac"))
    f, h = np.real(v["frequency"]), v["out"] / v["in"]
    aol = abs(h[f <= 0.02][0])
    assert abs(20 * math.log10(aol) - p.aol_db) < 0.5
    # unity-gain frequency of a single-pole model is GBW
    fu = math.exp(np.interp(0.0, -np.log(np.abs(h)), np.log(f)))
    assert abs(fu / p.gbw_hz - 1) < 0.05


@pytest.mark.ngspice
@pytest.mark.parametrize("name", OPAMPS)
def test_slew_rate_and_swing_in_tran(ngspice, name):
    p = PARTS[name]
    deck = _deck(name, ["VIN in 0 PULSE(-20 20 1u 1n 1n 10u 20u)", "RL out 0 10k",
                        f"XU in out out vcc vee {name}"], [".tran 10n 12u"])
    v = next(v for n, v in ngspice.run(deck) if n.startswith("tran"))
    t, y = np.real(v["time"]), np.real(v["out"])
    hi = 15 - p.swing_v
    assert abs(y.max() - hi) < 0.05            # clamps at the swing limit (hand: 15 V − swing)
    rise = (t > 1e-6) & (y > -hi + 2) & (y < hi - 2)
    sr = np.median(np.diff(y[rise]) / np.diff(t[rise]))
    assert abs(sr / p.slew_v_per_s - 1) < 0.1


@pytest.mark.ngspice
@pytest.mark.parametrize("name", OPAMPS)
def test_voltage_noise_and_flicker_corner(ngspice, name):
    p = PARTS[name]
    deck = _deck(name, ["VIN in 0 DC 0 AC 1", f"XU in out out vcc vee {name}"],
                 [".noise v(out) VIN dec 10 0.1 100k 1"])
    sp = next(v for n, v in ngspice.run(deck) if "onoise_spectrum" in v)
    f, n = np.real(sp["frequency"]), np.real(sp["onoise_spectrum"])
    for f0 in (0.1, p.fnc_hz, 10 * p.fnc_hz, 10e3):
        expect = p.en_white_v * math.sqrt(1 + p.fnc_hz / f0)   # hand: white with a 1/f corner
        got = float(np.interp(math.log(f0), np.log(f), n))
        assert abs(got / expect - 1) < 0.03, (f0, got, expect)


@pytest.mark.ngspice
@pytest.mark.parametrize("name", OPAMPS)
def test_current_noise_into_a_resistor(ngspice, name):
    """A follower fed through 1 GΩ: at 1 kHz its output noise is
    √(e_n² + 4kT·R + (i_n·R)²), with the source capacitance shorting nothing."""
    p = PARTS[name]
    r = 1e9
    deck = _deck(name, ["VIN src 0 DC 0 AC 1", f"RS src in {r:g} noisy=0",
                        f"XU in out out vcc vee {name}"], [".noise v(out) VIN lin 3 1k 3k 1"])
    sp = next(v for n, v in ngspice.run(deck) if "onoise_spectrum" in v)
    got = float(np.real(sp["onoise_spectrum"])[0])
    expect = math.sqrt(p.en_v ** 2 + (p.in_a * r) ** 2)      # e_n is the 1 kHz figure
    assert abs(got / expect - 1) < 0.03


@pytest.mark.ngspice
def test_inamp_gain_noise_and_bandwidth(ngspice):
    p = PARTS["AD8429"]
    rg = 60.4                                   # the datasheet's example for G = 100
    g = 1 + p.gain_k_ohm / rg
    deck = _deck("AD8429", ["VP inp 0 DC 0 AC 0.5", "VN inn 0 DC 0 AC -0.5",
                            f"RG rg1 rg2 {rg} noisy=0",
                            "XU inp inn rg1 rg2 0 out vcc vee AD8429"],
                 [".ac dec 20 1 10Meg"])
    v = next(v for n, v in ngspice.run(deck) if n.startswith("ac"))
    f, h = np.real(v["frequency"]), v["out"] / (v["inp"] - v["inn"])
    assert abs(abs(h[0]) / g - 1) < 0.005
    loss = -20 * np.log10(np.abs(h) / abs(h[0]))        # rises with f
    f3 = math.exp(np.interp(3.0103, loss, np.log(f)))
    assert abs(f3 / p.bw_hz_g100 - 1) < 0.15
    deck = _deck("AD8429", ["VP inp 0 DC 0 AC 1", "RIN inn 0 1e-3 noisy=0",
                            f"RG rg1 rg2 {rg} noisy=0",
                            "XU inp inn rg1 rg2 0 out vcc vee AD8429"],
                 [".noise v(out) VP lin 3 10k 12k 1"])
    sp = next(v for n, v in ngspice.run(deck) if "onoise_spectrum" in v)
    out = float(np.real(sp["onoise_spectrum"])[0])
    # hand: RTI √(e_ni² + (e_no/G)²) with the 1/f tail at 10 kHz
    rti = math.sqrt(p.en_in_white_v ** 2 * (1 + p.fnc_hz / 1e4) + (p.en_out_v / g) ** 2)
    assert abs(out / g / rti - 1) < 0.03


@pytest.mark.ngspice
@pytest.mark.parametrize("name", OPAMPS)
def test_model_meets_the_datasheet_density_at_its_frequency(ngspice, name):
    """The datasheet's e_n is a density at 1 kHz, 1/f part included."""
    p = PARTS[name]
    deck = _deck(name, ["VIN in 0 DC 0 AC 1", f"XU in out out vcc vee {name}"],
                 [f".noise v(out) VIN lin 3 {p.en_at_hz:g} {1.01 * p.en_at_hz:g} 1"])
    sp = next(v for n, v in ngspice.run(deck) if "onoise_spectrum" in v)
    assert abs(float(np.real(sp["onoise_spectrum"])[0]) / p.en_v - 1) < 0.01


def test_noise_resistor_value_is_en_squared_over_4kt():
    """5.1 nV/√Hz ↔ 1569 Ω at 27 °C (hand value)."""
    assert abs((5.1e-9) ** 2 / KT4 - 1569) < 2


@pytest.mark.ngspice
def test_inamp_voltage_and_current_noise_with_their_corners(ngspice):
    """The AD8429 model alone, each input fed through R = 10 kΩ, G = 100 (a
    noiseless RG): .noise referred to the input against the datasheet figures
    by hand, √(e_n(f)² + (e_no(f)/G)² + 2·(i_n(f)·R)² + 2·4kTR), with
    e_n(f) = e_n,w·√(1 + f_nc/f) and i_n(f) = i_n,w·√(1 + f_nc,i/f): at
    0.1 Hz and 1 Hz the current noise's 1/f part dominates, at 1 kHz the
    resistors' and the white current noise."""
    p = PARTS["AD8429"]
    rg, r = 60.4, 10e3
    g = 1 + p.gain_k_ohm / rg
    deck = _deck("AD8429", ["VP src 0 DC 0 AC 1", f"RS1 src inp {r:g}", f"RS2 inn 0 {r:g}",
                            f"RG rg1 rg2 {rg} noisy=0",
                            "XU inp inn rg1 rg2 0 out vcc vee AD8429"],
                 [".noise v(out) VP dec 10 0.1 10k 1"])
    sp = next(v for n, v in ngspice.run(deck) if "onoise_spectrum" in v)
    f, n = np.real(sp["frequency"]), np.real(sp["onoise_spectrum"])
    en_w = p.en_in_v / math.sqrt(1 + p.fnc_hz / 1e3)          # the 1 kHz figures, 1/f out
    in_w = p.in_a / math.sqrt(1 + p.in_fnc_hz / 1e3)
    for f0 in (0.1, 1.0, 1e3):
        en2 = en_w ** 2 * (1 + p.fnc_hz / f0) + (p.en_out_v / g) ** 2 * (1 + p.fnc_hz / f0)
        in2 = in_w ** 2 * (1 + p.in_fnc_hz / f0)
        expect = math.sqrt(en2 + 2 * in2 * r ** 2 + 2 * KT4 * r)
        got = float(np.exp(np.interp(math.log(f0), np.log(f), np.log(n)))) / g
        assert abs(got / expect - 1) < 0.03, (f0, got, expect)
    # the 1 kHz figures are the datasheet's: 1 nV/√Hz and 1.5 pA/√Hz
    assert (p.en_in_v, p.in_a) == (1.0e-9, 1.5e-12)


#: a test circuit of each part, its inputs off zero (the op-amps' and the
#: in-amp's outputs at a few volts, the reference at its 5 V)
_NOISELESS_BENCHES = {
    "OPA140": ["VIN in 0 DC 0.3 AC 1", "R1 in m 10k noisy=0", "R2 m out 47k noisy=0",
               "XU 0 m out vcc vee OPA140"],
    "OPA192": ["VIN in 0 DC -0.2 AC 1", "R1 in m 1k noisy=0", "R2 m out 33k noisy=0",
               "XU 0 m out vcc vee OPA192"],
    "AD8429": ["VP inp 0 DC 0.01 AC 0.5", "VN inn 0 DC -0.01 AC -0.5", "RG rg1 rg2 60.4 noisy=0",
               "XU inp inn rg1 rg2 0 out vcc vee AD8429"],
    "REF5050": ["XU vcc out 0 nr REF5050", "CNR nr 0 1u", "RL out 0 1k noisy=0",
                "VIN in 0 DC 0 AC 1", "RIN in nr 1Meg noisy=0"],
}


@pytest.mark.ngspice
@pytest.mark.parametrize("name", sorted(_NOISELESS_BENCHES))
def test_the_noiseless_models_are_the_same_circuit_at_dc_and_in_ac(ngspice, name):
    """models.lib without its noise generators (emit.models.NOISELESS, for
    Monte Carlo's decks, which run no .noise): the same subcircuits and
    ports, none of the generators, and each part's test circuit gives the
    same operating point (every node within 1 µV) and the same .ac
    response (1e-9) as with them; in .noise (the bench's resistors
    noiseless) the part makes its noise with them, none without."""
    from circuitgen.emit.models import NOISELESS
    full, bare = library([PARTS[name]]), library([PARTS[name]], noise=False)
    heads = [ln for ln in full.splitlines() if ln.lower().startswith((".subckt", ".ends"))]
    assert heads == [ln for ln in bare.splitlines() if ln.lower().startswith((".subckt", ".ends"))]
    assert NOISELESS in bare and NOISELESS not in full
    gens = ("rnoise", "inz", "gnz", "enz", "vnz", "ebg", ".model rnz")
    assert not [ln for ln in bare.lower().splitlines() if ln.startswith(gens)]
    assert [ln for ln in full.lower().splitlines() if ln.startswith(gens)]

    def run(lib, analyses):
        deck = "\n".join([f"* {name} noiseless", lib, "VCC vcc 0 DC 15", "VEE vee 0 DC -15",
                          *_NOISELESS_BENCHES[name], *analyses, ".end", ""])
        return ngspice.run(deck)
    (_, op_f), (_, ac_f) = run(full, [".op", ".ac dec 10 1 10Meg"])
    (_, op_b), (_, ac_b) = run(bare, [".op", ".ac dec 10 1 10Meg"])
    top = [k for k in op_b if k in ("out", "m", "nr", "in", "inp", "inn")]
    assert "out" in top
    for k in top:
        assert float(np.real(op_b[k][0])) == pytest.approx(float(np.real(op_f[k][0])), abs=1e-6), k
    assert np.allclose(ac_b["out"], ac_f["out"], rtol=1e-9, atol=1e-15)
    probe = [".noise v(out) VIN lin 2 1k 2k 1"] if name != "AD8429" else \
        [".noise v(out) VP lin 2 1k 2k 1"]
    noisy = next(v for n, v in run(full, probe) if "onoise_spectrum" in v)
    quiet = next(v for n, v in run(bare, probe) if "onoise_spectrum" in v)
    assert np.all(np.real(noisy["onoise_spectrum"]) > 1e-9)           # V/√Hz at the output
    assert np.all(np.real(quiet["onoise_spectrum"]) < 1e-6 * np.real(noisy["onoise_spectrum"]))
