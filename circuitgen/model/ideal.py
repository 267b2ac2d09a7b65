"""Ideal transfer functions of the plant, the sensors and the controller
(paper Eqs. 15, 19–26), in python-control, and the optimal IFF gain.

The plant input is DRIVE, the high-voltage amplifier's input, so the HV
amplifier's gain and bandwidth are part of the plant.
"""

import math
from functools import lru_cache

import control
import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["response", "db", "balanced", "as_built", "plant_displacement", "plant_force", "plant_strain", "filters",
           "position_estimate", "loop", "closed_loop", "min_damping",
           "alpha_iff_formula", "optimal_alpha"]

_s = control.tf("s")

#: The plant, estimate and loop functions below are pure functions of a
#: frozen Design and numbers, and a verify asks for the same ones a dozen
#: times (0.15 s of python-control arithmetic each time): they are cached.
#: The systems they return are shared, so callers treat them as immutable
#: (python-control's operators return new systems).
_cached = lru_cache(maxsize=64)


def response(tf, f_hz):
    """Complex frequency response of ``tf`` at the frequencies ``f_hz`` (Hz)."""
    return control.frequency_response(tf, 2 * np.pi * np.asarray(f_hz, dtype=float)).complex


def balanced(sys):
    """A state-space realization of ``sys`` with its states scaled so that
    the rows and columns of A have comparable norms
    (:func:`scipy.linalg.matrix_balance`).

    The controllable canonical form of a rational function of order 8 at
    kHz frequencies has coefficients over 30 decades, and its time response
    can diverge numerically although every pole is stable (a two-mode
    closed loop does); the balanced realization has the same transfer
    function and a well-conditioned A.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace

    Returns
    -------
    control.StateSpace
    """
    from scipy.linalg import matrix_balance
    s = control.ss(sys)
    a, (scale, _) = matrix_balance(s.A, permute=False, separate=True)
    return control.ss(a, s.B / scale[:, None], s.C * scale[None, :], s.D)


def db(x):
    """20·log10|x|, with a floor so that an exact zero gives a finite number."""
    return 20 * np.log10(np.maximum(np.abs(x), 1e-300))


def _w(f):
    return 2 * math.pi * f


@_cached
def plant_displacement(d):
    """DRIVE → displacement, m/V (Eq. 15 with the HV amplifier's pole); with
    higher modes (``plant.modes``) the sum of the modes, each with its share
    of the DC gain."""
    p = d.plant
    wp, wa = _w(p.resonance_hz), _w(p.hv_bandwidth_hz)
    if not p.modes:
        return (p.dc_gain_m_per_v * wp ** 2 / (_s ** 2 + 2 * p.damping_ratio * wp * _s + wp ** 2)
                * wa / (_s + wa))
    g = 0
    for fp, _, zeta, share in p.all_modes():
        w = _w(fp)
        g = g + share * w ** 2 / (_s ** 2 + 2 * zeta * w * _s + w ** 2)
    return p.dc_gain_m_per_v * g * wa / (_s + wa)


def _sensor_hp(d):
    whp = 1.0 / (d.force.bias_resistor_ohm * d.force.capacitance_f)
    return _s / (_s + whp)


@_cached
def plant_force(d, high_pass=True):
    """DRIVE → force-sensor voltage, V/V (Eqs. 19–20), with the buffer's
    parasitic high-pass (Eq. 11) unless ``high_pass`` is False."""
    p = d.plant
    if not p.modes:
        wp, wz = _w(p.resonance_hz), _w(p.zero_hz)
        num = (_s ** 2 + 2 * p.damping_ratio * wp * _s + wz ** 2) / wz ** 2
        g = d.force.sensitivity_v_per_m * num * plant_displacement(d)
    else:
        # collocated modes: each (ω_p/ω_z)²(s² + 2ζω_p s + ω_z²)/(s² + 2ζω_p s + ω_p²) with
        # its share of the DC gain; the sum is r∞ − Σ c_i ω_i²/(s² + …), all c_i > 0, whose
        # zeros interlace with its poles (one zero below each pole)
        wa = _w(p.hv_bandwidth_hz)
        g = 0
        for fp, fz, zeta, share in p.all_modes():
            w, wz = _w(fp), _w(fz)
            g = g + share * (w / wz) ** 2 * (_s ** 2 + 2 * zeta * w * _s + wz ** 2) / (
                _s ** 2 + 2 * zeta * w * _s + w ** 2)
        g = d.force.sensitivity_v_per_m * p.dc_gain_m_per_v * g * wa / (_s + wa)
    return g * _sensor_hp(d) if high_pass else g


@_cached
def plant_strain(d):
    """DRIVE → bridge-amplifier output, V/V (Eq. 6 with the measured gain)."""
    return d.strain.sensitivity_v_per_m * plant_displacement(d)


@_cached
def filters(fc_hz):
    """Normalised complementary filters (F_L, F_H) of Eq. 26 without gains."""
    wc = _w(fc_hz)
    return wc / (_s + wc), _s / (_s + wc)


@_cached
def position_estimate(d, g_l=None, g_h=None, fc_hz=None):
    """DRIVE → POS: g_L F_L V_strain + g_H F_H V_force, as one rational function."""
    g_l = d.g_l if g_l is None else g_l
    g_h = d.g_h if g_h is None else g_h
    fl, fh = filters(d.fc_hz if fc_hz is None else fc_hz)
    return control.minreal(g_l * fl * plant_strain(d) + g_h * fh * plant_force(d),
                           verbose=False)


def loop(d, alpha, **est):
    """Loop gain (α/s)·P of the dual-sensor IFF loop (Fig. 11); ``est`` may
    give the estimate's g_l, g_h, fc_hz (e.g. the realized ones)."""
    return alpha / _s * position_estimate(d, **est)


@_cached
def closed_loop(d, alpha, **est):
    """REF → displacement (Eq. 27) and REF → POS."""
    c = alpha / _s
    p = position_estimate(d, **est)
    gd = plant_displacement(d)
    return (control.minreal(c * gd / (1 + c * p), verbose=False),
            control.minreal(c * p / (1 + c * p), verbose=False))


def as_built(realized):
    """(α, estimate keywords) of the board as built, from Synthesis.realized:
    the ideal model with the realized α, g_L, g_H and f_c."""
    r = realized
    return r["alpha"]["realized"], {"g_l": r["g_l"]["realized"], "g_h": r["g_h"]["realized"],
                                     "fc_hz": r["fc"]["realized"]}


def min_damping(d, alpha, **est):
    """Smallest damping ratio of the closed-loop poles; −inf if unstable."""
    cl = control.feedback(loop(d, alpha, **est), 1)
    poles = control.poles(cl)
    if np.any(poles.real >= 0):
        return -math.inf
    return float(np.min(-poles.real / np.abs(poles)))


def alpha_iff_formula(d):
    """Eq. 23 for the normalised plant: α* = ω_p (ω_z/ω_p)^{3/2}."""
    wp, wz = _w(d.plant.resonance_hz), _w(d.plant.zero_hz)
    return wp * (wz / wp) ** 1.5


def optimal_alpha(d):
    """The α that maximises the smallest closed-loop damping ratio (root
    locus, §6), searched around Eq. 23. Returns (alpha, damping_ratio)."""
    a0 = alpha_iff_formula(d)
    res = minimize_scalar(lambda la: -min_damping(d, math.exp(la)),
                          bounds=(math.log(a0 / 20), math.log(a0 * 20)),
                          method="bounded", options={"xatol": 1e-4})
    a = math.exp(res.x)
    return a, min_damping(d, a)
