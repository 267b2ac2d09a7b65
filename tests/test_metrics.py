"""circuitgen.metrics against hand-derived values (issue 3: plant fit)."""

import dataclasses
import math
from dataclasses import replace

import control
import numpy as np
import pytest

from circuitgen.model import ideal
from circuitgen.analysis import response as metrics
from circuitgen.model.design import Design

TWO_PI = 2 * math.pi


def _design(fp=2400.0, fz=1200.0, zeta=0.01, hv_hz=22e3, fc=10.0, alpha=7700.0):
    d = Design(alpha=alpha, fc_hz=fc)
    return replace(d, plant=replace(d.plant, resonance_hz=fp, zero_hz=fz,
                                    damping_ratio=zeta, hv_bandwidth_hz=hv_hz))


def _second_order(fn, zeta):
    wn = TWO_PI * fn
    return control.tf([wn ** 2], [1, 2 * zeta * wn, wn ** 2])


# --- generic peak and bandwidth ------------------------------------------

@pytest.mark.parametrize("zeta", [0.002, 0.01, 0.1])
def test_second_order_peak_exact(zeta):
    # |G| peaks at ω_n √(1 − 2ζ²) with height 1/(2ζ√(1 − ζ²)); the peak is
    # narrower than the grid spacing for ζ = 0.002 (half-width 4.8 Hz, grid 7 Hz)
    fn = 2400.0
    f, db = metrics.peak_response(_second_order(fn, zeta))
    assert f == pytest.approx(fn * math.sqrt(1 - 2 * zeta ** 2), rel=1e-7)
    assert db == pytest.approx(20 * math.log10(1 / (2 * zeta * math.sqrt(1 - zeta ** 2))),
                               abs=1e-8)


def test_no_peak_is_dc():
    # first-order and critically damped responses never exceed their DC value
    assert metrics.peak_response(control.tf([1], [1e-3, 1])) == (0.0, 0.0)
    assert metrics.peak_response(_second_order(100.0, 1 / math.sqrt(2))) == (0.0, 0.0)


def test_first_order_bandwidth():
    wc = TWO_PI * 123.4
    assert metrics.bandwidth_hz(control.tf([3 * wc], [1, wc])) == pytest.approx(123.4, rel=1e-9)


@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.5, 1 / math.sqrt(2), 1.0, 2.0])
def test_second_order_bandwidth(zeta):
    # |G|² = ½  ⇔  ω/ω_n = √(1 − 2ζ² + √(4ζ⁴ − 4ζ² + 2))
    fn = 1800.0
    expect = fn * math.sqrt(1 - 2 * zeta ** 2 + math.sqrt(4 * zeta ** 4 - 4 * zeta ** 2 + 2))
    assert metrics.bandwidth_hz(_second_order(fn, zeta)) == pytest.approx(expect, rel=1e-9)


def test_bandwidth_level_and_unity_dc_independent():
    # the figure is relative to DC: a gain of 1e-6 m/V does not change it
    g = _second_order(1000.0, 0.5)
    assert metrics.bandwidth_hz(1e-6 * g) == pytest.approx(metrics.bandwidth_hz(g), rel=1e-12)
    # level 1/2 of a first-order: ω = √3 ω_c
    wc = TWO_PI * 50.0
    assert metrics.bandwidth_hz(control.tf([wc], [1, wc]), level=0.5) == \
        pytest.approx(50.0 * math.sqrt(3), rel=1e-9)


def test_integrator_has_no_dc_value():
    with pytest.raises(ValueError, match="DC"):
        metrics.peak_response(control.tf([1], [1, 0]))


# --- the plant and the loop ----------------------------------------------

def test_open_loop_resonance_light_damping():
    # HV pole far away: peak at f_p √(1 − 2ζ²), height ≈ 1/(2ζ)
    zeta = 0.002
    f, db = metrics.open_loop_resonance(_design(zeta=zeta, hv_hz=1e9))
    assert f == pytest.approx(2400.0 * math.sqrt(1 - 2 * zeta ** 2), rel=1e-7)
    assert db == pytest.approx(20 * math.log10(1 / (2 * zeta)), abs=1e-4)


def test_hv_pole_lowers_peak_as_predicted():
    # with the 22 kHz pole the peak drops by |ω_a/(jω_r + ω_a)| ≈ 0.051 dB at 2.4 kHz
    zeta = 0.002
    _, db = metrics.open_loop_resonance(_design(zeta=zeta, hv_hz=22e3))
    hv = 20 * math.log10(1 / math.hypot(1, 2400 / 22e3))
    assert db == pytest.approx(20 * math.log10(1 / (2 * zeta)) + hv, abs=2e-3)


def _ideal_cubic(fp, fz, alpha, zeta=0.0):
    """Denominator of REF → d of the normalised single mode without the HV
    pole and the filters: α ω_p² / (s D + a N), D = s² + 2ζω_p s + ω_p²,
    N = s² + 2ζω_p s + ω_z², a = α ω_p²/ω_z²; the numerator is the constant
    term a ω_z² = α ω_p² (unit DC gain)."""
    wp, wz = TWO_PI * fp, TWO_PI * fz
    a = alpha * wp ** 2 / wz ** 2
    c = 2 * zeta * wp
    return np.array([1.0, c + a, wp ** 2 + a * c, a * wz ** 2])


def test_closed_loop_bandwidth_against_cubic():
    # |D(jω)|² = (a0 − a2 ω²)² + ω²(a1 − ω²)² = 2 a0² solved as a cubic in x = ω²
    fp, fz, alpha = 2400.0, 1200.0, 7700.0
    _, a2, a1, a0 = _ideal_cubic(fp, fz, alpha)
    # x³ + (a2² − 2 a1) x² + (a1² − 2 a0 a2) x + a0² − 2 a0² = 0
    roots = np.roots([1.0, a2 ** 2 - 2 * a1, a1 ** 2 - 2 * a0 * a2, -a0 ** 2])
    x = min(r.real for r in roots if abs(r.imag) < 1e-6 * abs(r) and r.real > 0)
    expect = math.sqrt(x) / TWO_PI
    got = metrics.closed_loop_bandwidth(_design(fp, fz, 1e-7, hv_hz=1e9, fc=0.5), alpha)
    assert got == pytest.approx(expect, rel=5e-4)


def test_damping_readings_against_cubic():
    fp, fz, alpha, zeta = 2400.0, 1200.0, 7700.0, 0.002
    d = _design(fp, fz, zeta, hv_hz=1e9, fc=0.5)
    at_db, peak_db = metrics.damping_db(d, alpha)
    den = _ideal_cubic(fp, fz, alpha, zeta)
    f_r = fp * math.sqrt(1 - 2 * zeta ** 2)
    t_at = abs(den[-1] / np.polyval(den, 1j * TWO_PI * f_r))
    ol_db = 20 * math.log10(1 / (2 * zeta * math.sqrt(1 - zeta ** 2)))
    assert at_db == pytest.approx(ol_db - 20 * math.log10(t_at), abs=1e-3)
    w = TWO_PI * np.logspace(2, 4, 20001)
    cl_peak = max(1.0, np.max(np.abs(den[-1] / np.polyval(den, 1j * w))))
    assert peak_db == pytest.approx(ol_db - 20 * math.log10(cl_peak), abs=0.01)
    # the two readings differ by the closed loop's peak plus its roll-off at f_r
    assert at_db - peak_db > 10.0


def test_min_damping_against_cubic_roots():
    fp, fz = 2400.0, 1200.0
    d = _design(fp, fz, 1e-7, hv_hz=1e9, fc=0.5)
    for alpha in (2000.0, 5331.0, 7700.0, 20000.0):
        r = np.roots(_ideal_cubic(fp, fz, alpha))
        c = r[np.abs(r.imag) > 0]
        expect = float(np.min(-c.real / np.abs(c)))
        assert ideal.min_damping(d, alpha) == pytest.approx(expect, abs=1e-3), alpha


@pytest.mark.parametrize("ratio", [0.5, 0.8, 0.9])
def test_iff_maximum_damping_preumont(ratio):
    # ξ_max = (ω_p − ω_z)/(2 ω_z) at α g₀ = ω_p √(ω_p/ω_z), g₀ = ω_p²/ω_z²
    fp = 2400.0
    fz = ratio * fp
    d = _design(fp, fz, 1e-5, hv_hz=1e9, fc=1.0)
    a, xi = ideal.optimal_alpha(d)
    assert xi == pytest.approx((fp - fz) / (2 * fz), rel=5e-3)
    wp, wz = TWO_PI * fp, TWO_PI * fz
    assert a == pytest.approx(wp * math.sqrt(wp / wz) * wz ** 2 / wp ** 2, rel=5e-3)
    # it is a maximum: both neighbours are less damped
    assert ideal.min_damping(d, 0.8 * a) < xi and ideal.min_damping(d, 1.25 * a) < xi


# --- LoopMetrics ----------------------------------------------------------

def test_loop_metrics_against_python_control():
    """Each figure of loop_metrics read again, without circuitgen's peak and
    crossing search, from the systems themselves: the peaks and levels from
    python-control's frequency response on a dense grid (no refinement: the
    bounds are the grid's spacing), the bandwidth by control.bandwidth at
    −3.0103 dB, the damping ratio by control.damp on the loop gain closed by
    control.feedback (its poles computed from the loop, not from Eq. 27's
    denominator)."""
    d = _design()
    m = metrics.loop_metrics(d)
    assert m.alpha == 7700.0 and m.fc_hz == 10.0

    def mag(sys, f):
        h = control.frequency_response(sys, TWO_PI * np.asarray(f, dtype=float))
        return np.abs(np.asarray(h.complex).reshape(-1)) / abs(float(control.dcgain(sys)))

    gd = ideal.plant_displacement(d)                 # DRIVE → d
    f = np.linspace(2300.0, 2500.0, 20001)           # 0.01 Hz steps
    h = mag(gd, f)
    i = int(np.argmax(h))
    assert m.resonance_hz == pytest.approx(f[i], abs=0.01)
    assert m.resonance_peak_db == pytest.approx(20 * math.log10(h[i]), abs=1e-6)
    t = ideal.closed_loop(d, 7700.0)[0]              # REF → d
    fcl = np.logspace(2, 4, 40001)                   # 0.012 % steps
    hcl = mag(t, fcl)
    j = int(np.argmax(hcl))
    assert hcl[j] > 1.0                              # this loop has a resonant peak
    assert m.closed_loop_peak_hz == pytest.approx(fcl[j], rel=2e-4)
    assert m.closed_loop_peak_db == pytest.approx(20 * math.log10(hcl[j]), abs=1e-6)
    at = mag(t, [m.resonance_hz])[0]
    assert m.closed_loop_at_resonance_db == pytest.approx(20 * math.log10(at), abs=1e-9)
    assert m.damping_at_resonance_db == pytest.approx(20 * math.log10(h[i] / at), abs=1e-5)
    assert m.damping_peak_db == pytest.approx(20 * math.log10(h[i] / hcl[j]), abs=1e-5)
    bw = float(control.bandwidth(t, dbdrop=20 * math.log10(1 / math.sqrt(2))))
    assert m.bandwidth_hz == pytest.approx(bw / TWO_PI, rel=1e-6)
    _wn, zeta, poles = control.damp(control.feedback(ideal.loop(d, 7700.0), 1), doprint=False)
    assert np.all(np.real(poles) < 0)
    assert m.min_damping_ratio == pytest.approx(float(np.min(zeta)), rel=1e-6)
    dd = m.as_dict()
    assert set(dd) == {f.name for f in dataclasses.fields(metrics.LoopMetrics)}
    assert all(isinstance(v, float) for v in dd.values())
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.alpha = 1.0


def test_alpha_none_uses_root_locus_optimum():
    d = _design(alpha=None)
    a, xi = ideal.optimal_alpha(d)
    m = metrics.loop_metrics(d)
    assert m.alpha == pytest.approx(a, rel=1e-9)
    assert m.min_damping_ratio == pytest.approx(xi, rel=1e-9)


def test_facts_single_mode_model():
    # FACTS.md: ω_z = ω_p/2, 1 % damping, α = 7700 → ≈1.79 kHz, ≈31 dB, ξ ≈ 0.39
    m = metrics.loop_metrics(_design())
    assert m.resonance_hz == pytest.approx(2400.0, rel=1e-3)
    assert m.bandwidth_hz == pytest.approx(1.79e3, rel=0.03)
    assert m.damping_peak_db == pytest.approx(31.0, abs=0.5)
    assert m.min_damping_ratio == pytest.approx(0.40, abs=0.015)


def test_plant_fit_doc_is_current():
    """docs/plant-fit.md's figures for its recommended fit (resonance_hz =
    2620, zero_hz = 1427, damping_ratio = 0.009603, 0.72 µm/V) were computed
    with this code, and are the defaults: a check that the document is
    current, not a proof of the metrics (the hand-derived tests above are
    that). The triangle figures are checked against ngspice in verify."""
    d = replace(_design(2620.0, 1427.0, 0.009603),
                plant=replace(_design(2620.0, 1427.0, 0.009603).plant, dc_gain_m_per_v=0.72e-6))
    assert Design().plant == d.plant
    m = metrics.loop_metrics(d)
    assert m.resonance_hz == pytest.approx(2620, abs=0.5)
    assert m.damping_peak_db == pytest.approx(32.67, abs=0.01)
    assert m.bandwidth_hz == pytest.approx(2103, abs=0.5)
    assert m.min_damping_ratio == pytest.approx(0.4387, abs=2e-4)
    assert m.closed_loop_peak_db == pytest.approx(1.60, abs=0.01)
    a, xi = ideal.optimal_alpha(d)
    assert a == pytest.approx(6280.0, rel=0.005)
    assert xi == pytest.approx(0.4965, abs=1e-3)
