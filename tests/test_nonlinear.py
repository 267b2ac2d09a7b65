"""Hysteresis and creep of the actuator (Figs. 16 and 17) in ngspice, on
the generated board, against hand computations:

* open-loop hysteresis: the Bouc–Wen equation integrated here in numpy on
  the same input (the mechanics quasi-static at 10 Hz, 0.4 % of the way to
  the 2.6 kHz resonance);
* open-loop creep: the lags' step responses and the Bouc–Wen jump of a step,
  h = a/(β+γ)·(1 − e^{−(β+γ)V}), in closed form;
* closed-loop hysteresis: bounded by the loop gain at 10 Hz by hand (the
  lag of REF → d and |S| ≈ ω/α);
* closed-loop drift: the force sensor's high-pass through F_H, by hand.
The stage's parameters are the ones fitted to the paper (docs/nonlinear.md)."""

import math

import numpy as np
import pytest

from circuitgen.io.design_file import design_from_dict
from circuitgen.model.design import validate
from circuitgen.core.errors import DesignFileError, ParameterError

HYST = {"a": 0.41, "beta_per_v": 0.01, "gamma_per_v": 0.01}
CREEP = {"fraction": 0.124, "tau_min_s": 1.0, "tau_max_s": 100.0, "sections": 3}
K = 0.72e-6 / 20          # m per actuator volt (the default DC gain, HV gain 20)



#: with tests/test_report.py, which draws the report of the same build
XDIST_GROUP = "nonlinear_stage"


@pytest.fixture(scope="module")
def built(nonlinear_stage_build):
    """The stage with both tables, built and verified (its report:
    tests/test_report.py)."""
    return nonlinear_stage_build


@pytest.fixture(scope="module")
def traces(built):
    from circuitgen.sim import Results
    res = Results.load(built / "results.npz")
    out = {}
    for k, tr in res.traces.items():
        if k.startswith("nonlinear_"):
            out[k.removeprefix("nonlinear_")] = (tr.t, tr["d"], tr.signals.get("u"))
    return out


@pytest.mark.ngspice
def test_verify_carries_the_four_figures(built, traces):
    import json
    from circuitgen.sim.actuator import creep_pct, hysteresis_pct
    vj = json.loads((built / "verify.json").read_text())
    checks = {c["id"]: c for c in vj["checks"]}
    t, d, u = traces["hysteresis_open"]
    assert checks["paper.hysteresis_ol_pct"]["value"] == pytest.approx(hysteresis_pct(t, d, u))
    t, d, _ = traces["creep_closed"]
    assert checks["paper.creep_cl_pct"]["value"] == pytest.approx(creep_pct(t, d))
    for key, paper in (("hysteresis_ol_pct", 8.5), ("hysteresis_cl_pct", 0.46),
                       ("creep_ol_pct", 9.7), ("creep_cl_pct", 0.0)):
        c = checks[f"paper.{key}"]
        assert c["status"] == "INFO" and c["unit"] == "%" and c["reference"] == paper


def _bouc_wen_last(v, sel, a=HYST["a"], b=HYST["beta_per_v"], g=HYST["gamma_per_v"]):
    """Hysteresis % of the samples ``sel`` of V_a − h, h by Euler steps."""
    h = np.zeros_like(v)
    for k in range(len(v) - 1):
        dv = v[k + 1] - v[k]
        h[k + 1] = h[k] + a * dv - b * abs(dv) * h[k] - g * dv * abs(h[k])
    x, vv = (v - h)[sel], v[sel]
    c = np.polyfit(vv, x, 1)
    return np.max(np.abs(x - np.polyval(c, vv))) / (x.max() - x.min()) * 100


@pytest.mark.ngspice
def test_open_loop_hysteresis(traces):
    from circuitgen.sim.actuator import hysteresis_pct
    t, d, u = traces["hysteresis_open"]
    ng = hysteresis_pct(t, d, u)
    # the same input, finely resampled, through the Bouc–Wen equation by hand
    tt = np.linspace(0, t[-1], 200001)
    v = 20 * np.interp(tt, t, u)
    hand = _bouc_wen_last(v, tt >= 0.4)           # the state runs over the whole ramp
    assert ng == pytest.approx(hand, rel=0.05)
    assert ng == pytest.approx(8.5, rel=0.20)     # the paper's Fig. 16, within 20 %


@pytest.mark.ngspice
def test_open_loop_creep(traces):
    from circuitgen.sim.actuator import creep_pct
    t, d, _ = traces["creep_open"]
    v = 196.0
    taus = [1.0, 10.0, 100.0]
    w = CREEP["fraction"] / 3
    s = HYST["beta_per_v"] + HYST["gamma_per_v"]
    h = HYST["a"] / s * (1 - math.exp(-s * v))
    drift = v * sum(w * (math.exp(-0.05 / x) - math.exp(-(50 - 2e-3) / x)) for x in taus)
    pp = v - h + v * sum(w * (1 - math.exp(-(50 - 2e-3) / x)) for x in taus)
    assert creep_pct(t, d) == pytest.approx(100 * drift / pp, rel=0.02)
    assert creep_pct(t, d) == pytest.approx(9.7, rel=0.20)     # Fig. 17, within 20 %
    assert d.max() == pytest.approx(K * pp, rel=0.02)


@pytest.mark.ngspice
def test_closed_loop_hysteresis_against_the_loop_gain(traces):
    """At 10 Hz, with the loop gain L = (α/jω)·P by hand: REF → d is
    1/(P + jω/α), P = F_L + F_H·jω/(jω + ω_hp) (unity sensitivities), a lag
    φ that alone reads as 50·sin φ % of hysteresis; the actuator's own
    hysteresis is left at |S| ≈ ω/α times its open-loop figure at the
    fundamental, more at its harmonics (here up to 5×)."""
    from circuitgen.sim.actuator import hysteresis_pct
    t, d, u = traces["hysteresis_closed"]
    cl = hysteresis_pct(t, d, u)
    ol = hysteresis_pct(*traces["hysteresis_open"])
    w, alpha = 2 * math.pi * 10.0, 7700.0
    wc, whp = 2 * math.pi * 10.0, 1 / (100e6 * 30e-9)
    p = wc / (1j * w + wc) + (1j * w / (1j * w + wc)) * (1j * w / (1j * w + whp))
    phi = abs(np.angle(1 / (p + 1j * w / alpha)))
    lag_pct = 50 * math.sin(phi)
    assert lag_pct < cl < lag_pct + 5 * (w / alpha) * ol
    assert cl < ol / 10                            # the loop removes most of it


@pytest.mark.ngspice
def test_closed_loop_drift_is_the_force_high_pass(traces):
    """The loop removes the creep; what is left is the force path's error
    F_H·(HP − 1)·d of the step: (ω_hp/(ω_c − ω_hp))·(e^{−ω_hp t} − e^{−ω_c t}),
    0.50 % at 50 ms, gone after 50 s."""
    from circuitgen.sim.actuator import creep_pct
    t, d, _ = traces["creep_closed"]
    wc, whp = 2 * math.pi * 10.0, 1 / (100e6 * 30e-9)

    def err(x):
        return whp / (wc - whp) * (math.exp(-whp * x) - math.exp(-wc * x))
    hand = 100 * (err(0.05) - err(50.0))
    assert creep_pct(t, d) == pytest.approx(hand, rel=0.15)
    ol = creep_pct(*traces["creep_open"][:2])
    assert creep_pct(t, d) < ol / 10


def test_default_design_has_no_nonlinear_checks(ref_build):
    from circuitgen.io.readback import read_build
    from circuitgen.verify.checks import VerifyResult
    from circuitgen.verify.nonlinear import nonlinear_checks
    res = VerifyResult()
    nonlinear_checks(read_build(ref_build[0]), res)
    assert res.checks == [] and "nonlinear" not in res.figures


@pytest.mark.parametrize("plant, error, word", [
    ({"hysteresis": {"a": 0.4, "beta_per_v": 0.01}}, DesignFileError, "missing key gamma_per_v"),
    ({"creep": {**CREEP, "speed": 1}}, DesignFileError, "unknown key speed"),
    ({"creep": {**CREEP, "sections": 2.5}}, ParameterError, "sections"),
    ({"creep": {**CREEP, "tau_min_s": 200.0}}, ParameterError, "tau_min_s"),
    ({"hysteresis": {**HYST, "a": -0.1}}, ParameterError, "plant.hysteresis.a"),
])
def test_bad_tables_are_refused(plant, error, word):
    with pytest.raises(error, match=word):
        validate(design_from_dict({"plant": plant}))


def test_tables_round_trip_through_design_json():
    d = validate(design_from_dict({"plant": {"hysteresis": HYST, "creep": CREEP}}))
    assert design_from_dict(d.to_dict()) == d
    assert d.plant.creep.sections == 3
