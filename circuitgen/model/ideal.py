"""Ideal transfer functions of the plant, the sensors and the controller
(paper Eqs. 15, 19–26), in python-control, and the optimal IFF gain.

The plant input is DRIVE, the high-voltage amplifier's input, so the HV
amplifier's gain and bandwidth are part of the plant. Every function here
is built from one set of polynomials (:func:`plant_polynomials`): the
stage's modes over their common denominator, the force sensor's zeros, the
HV amplifier's pole; the closed loop is written out from them
(:func:`closed_loop_polynomials`), so that no pole-zero pair has to be
cancelled numerically and the Monte Carlo, the identification and verify
read the same rational functions.

>>> from circuitgen.model.design import Design
>>> d = Design(alpha=7700.0, fc_hz=10.0)
>>> round(float(np.abs(response(plant_displacement(d), [1e-3])[0])) / d.plant.dc_gain_m_per_v, 6)
1.0
>>> round(min_damping(d, 7700.0), 3)          # the designed gains; verify's 0.441 is as built
0.439
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitgen.model.design import Design

# python-control is imported inside the functions that use it: with scipy.signal and
# matplotlib it takes about a second, which `circuitgen --help`, a build without
# verify and a worker process need not pay
if TYPE_CHECKING:
    import control

__all__ = ["response", "db", "balanced", "as_built", "mode_polynomials", "plant_polynomials",
           "plant_displacement",
           "plant_force", "plant_strain", "filters", "position_estimate", "loop", "closed_loop",
           "closed_loop_polynomials", "min_damping", "alpha_iff_formula", "optimal_alpha",
           "Poly"]

#: polynomial coefficients, highest power first (numpy.polyval's order)
Poly = NDArray[Any]

#: The plant, estimate and loop functions below are pure functions of a
#: frozen Design and numbers, and a verify asks for the same ones a dozen
#: times: they are cached. The systems they return are shared, so callers
#: treat them as immutable (python-control's operators return new systems).
_cached = lru_cache(maxsize=64)


def response(tf: Any, f_hz: ArrayLike) -> NDArray[np.complex128]:
    """Complex frequency response of ``tf`` at the frequencies ``f_hz`` (Hz)."""
    import control
    return control.frequency_response(tf, 2 * np.pi * np.asarray(f_hz, dtype=float)).complex


def balanced(sys: Any) -> control.StateSpace:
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
    import control
    from scipy.linalg import matrix_balance     # SciPy's linalg and optimize: as control, when used
    s = control.ss(sys)
    a, (scale, _) = matrix_balance(s.A, permute=False, separate=True)
    return control.ss(a, s.B / scale[:, None], s.C * scale[None, :], s.D)


def db(x: ArrayLike) -> NDArray[np.float64]:
    """20·log10|x|, with a floor so that an exact zero gives a finite number.

    >>> float(db(10.0)), float(db(0.0))
    (20.0, -6000.0)
    """
    return 20 * np.log10(np.maximum(np.abs(x), 1e-300))


def _w(f: float) -> float:
    return 2 * math.pi * f


def _quad(w: float, zeta: float, w0: float | None = None) -> Poly:
    """s² + 2ζw s + w0² (w0 = w unless given)."""
    return np.array([1.0, 2 * zeta * w, (w if w0 is None else w0) ** 2])


def mode_polynomials(modes: Sequence[tuple[float, float, float, float]], hv_bandwidth_hz: float,
                     dc_gain_m_per_v: float) -> tuple[Poly, Poly, Poly]:
    """(N_d, N_f, D) of a stage of ``modes`` (resonance Hz, zero Hz, damping
    ratio, share of the DC gain) driven through the HV amplifier's pole:
    DRIVE → displacement is N_d/D (m/V), DRIVE → the force sensor's
    open-circuit voltage per V/m of sensitivity, before the buffer's
    high-pass, is N_f/D. D is every mode's s² + 2ζω_p s + ω_p² and the HV
    amplifier's s + ω_a: the modes over their common denominator (Eq. 15 for
    each, Eqs. 19–20 for the force: mode i with the zero ω_z,i below its
    ω_p,i, F_s = F_a − k_a·d_i summed, collocated).

    >>> nd, nf, den = mode_polynomials([(2000.0, 1000.0, 0.01, 1.0)], 20e3, 1e-6)
    >>> round(float(nd[-1] / den[-1]) * 1e6, 12), round(float(nf[-1] / den[-1]) * 1e6, 12)
    (1.0, 1.0)
    """
    wa = _w(hv_bandwidth_hz)
    ms = [(_w(fp), _w(fz), zeta, share) for fp, fz, zeta, share in modes]
    dens = [_quad(w, zeta) for w, _wz, zeta, _sh in ms]
    den = np.polymul(np.array([1.0, wa]), _product(dens))
    nd: Poly = np.zeros(1)
    nf: Poly = np.zeros(1)
    for i, (w, wz, zeta, share) in enumerate(ms):
        others = _product(dens[:i] + dens[i + 1:])
        nd = np.polyadd(nd, share * w ** 2 * others)
        nf = np.polyadd(nf, share * (w / wz) ** 2 * np.polymul(_quad(w, zeta, wz), others))
    k = dc_gain_m_per_v * wa
    return k * nd, k * nf, den


@_cached
def plant_polynomials(d: Design) -> tuple[Poly, Poly, Poly]:
    """(N_d, N_f, D) of the design's stage (:func:`mode_polynomials` of its
    modes, HV amplifier and DC gain)."""
    p = d.plant
    return mode_polynomials(p.all_modes(), p.hv_bandwidth_hz, p.dc_gain_m_per_v)


def _product(polys: list[Poly]) -> Poly:
    out: Poly = np.ones(1)
    for q in polys:
        out = np.polymul(out, q)
    return out


def _w_hp(d: Design) -> float:
    """The force buffer's high-pass 1/(R C), rad/s (Eq. 11)."""
    return 1.0 / (d.force.bias_resistor_ohm * d.force.capacitance_f)


@_cached
def plant_displacement(d: Design) -> control.TransferFunction:
    """DRIVE → displacement, m/V (Eq. 15 with the HV amplifier's pole); with
    higher modes (``plant.modes``) the sum of the modes, each with its share
    of the DC gain."""
    import control
    nd, _nf, den = plant_polynomials(d)
    return control.tf(nd, den)


@_cached
def plant_force(d: Design, high_pass: bool = True) -> control.TransferFunction:
    """DRIVE → force-sensor voltage, V/V (Eqs. 19–20), with the buffer's
    parasitic high-pass (Eq. 11) unless ``high_pass`` is False."""
    import control
    _nd, nf, den = plant_polynomials(d)
    num = d.force.sensitivity_v_per_m * nf
    if not high_pass:
        return control.tf(num, den)
    return control.tf(np.polymul(num, [1.0, 0.0]), np.polymul(den, [1.0, _w_hp(d)]))


@_cached
def plant_strain(d: Design) -> control.TransferFunction:
    """DRIVE → bridge-amplifier output, V/V (Eq. 6 with the measured gain)."""
    import control
    nd, _nf, den = plant_polynomials(d)
    return control.tf(d.strain.sensitivity_v_per_m * nd, den)


@_cached
def filters(fc_hz: float) -> tuple[control.TransferFunction, control.TransferFunction]:
    """Normalised complementary filters (F_L, F_H) of Eq. 26 without gains."""
    import control
    wc = _w(fc_hz)
    return control.tf([wc], [1.0, wc]), control.tf([1.0, 0.0], [1.0, wc])


def _estimate_polynomials(d: Design, g_l: float, g_h: float, fc_hz: float) -> tuple[Poly, Poly]:
    """(N_p, D_p): DRIVE → POS = g_L F_L V_strain + g_H F_H V_force is
    N_p/D_p with D_p = D (s + ω_c)(s + ω_hp)."""
    nd, nf, den = plant_polynomials(d)
    wc, whp = _w(fc_hz), _w_hp(d)
    strain = g_l * d.strain.sensitivity_v_per_m * wc * np.polymul([1.0, whp], nd)
    force = g_h * d.force.sensitivity_v_per_m * np.polymul([1.0, 0.0, 0.0], nf)
    return np.polyadd(strain, force), np.polymul(den, np.polymul([1.0, wc], [1.0, whp]))


def _est(d: Design, g_l: float | None, g_h: float | None,
         fc_hz: float | None) -> tuple[float, float, float]:
    return (d.g_l if g_l is None else g_l, d.g_h if g_h is None else g_h,
            d.fc_hz if fc_hz is None else fc_hz)


@_cached
def position_estimate(d: Design, g_l: float | None = None, g_h: float | None = None,
                      fc_hz: float | None = None) -> control.TransferFunction:
    """DRIVE → POS: g_L F_L V_strain + g_H F_H V_force, as one rational function."""
    import control
    return control.tf(*_estimate_polynomials(d, *_est(d, g_l, g_h, fc_hz)))


def loop(d: Design, alpha: float, **est: float) -> control.TransferFunction:
    """Loop gain (α/s)·P of the dual-sensor IFF loop (Fig. 11); ``est`` may
    give the estimate's g_l, g_h, fc_hz (e.g. the realized ones)."""
    import control
    num, den = _estimate_polynomials(d, *_est(d, est.get("g_l"), est.get("g_h"),
                                              est.get("fc_hz")))
    return control.tf(alpha * num, np.polymul(den, [1.0, 0.0]))


def closed_loop_polynomials(d: Design, alpha: float, g_l: float | None = None,
                            g_h: float | None = None,
                            fc_hz: float | None = None) -> tuple[Poly, Poly, Poly]:
    """(N_d, N_pos, D) of the closed loop (Eq. 27): REF → displacement is
    N_d/D (m/V), REF → POS is N_pos/D. With C = α/s, G_d = N_g/D_g and the
    estimate P = N_p/(D_g (s + ω_c)(s + ω_hp)):
    d/REF = α N_g (s + ω_c)(s + ω_hp) / (s D_p + α N_p), written out so that
    the plant's own poles D_g, common to G_d and P, need no cancelling."""
    g_l, g_h, fc_hz = _est(d, g_l, g_h, fc_hz)
    nd, _nf, _den = plant_polynomials(d)
    n_p, d_p = _estimate_polynomials(d, g_l, g_h, fc_hz)
    wc, whp = _w(fc_hz), _w_hp(d)
    den = np.polyadd(np.polymul([1.0, 0.0], d_p), alpha * n_p)
    # D_p = D_g (s + ω_c)(s + ω_hp): in d/REF the D_g of G_d and of D_p cancel
    # exactly, leaving (s + ω_c)(s + ω_hp) over the same denominator
    num_d = alpha * np.polymul(nd, np.polymul([1.0, wc], [1.0, whp]))
    return num_d, alpha * n_p, den


@_cached
def closed_loop(d: Design, alpha: float,
                **est: float) -> tuple[control.TransferFunction, control.TransferFunction]:
    """REF → displacement (Eq. 27) and REF → POS."""
    import control
    num_d, num_pos, den = closed_loop_polynomials(d, alpha, **est)
    return control.tf(num_d, den), control.tf(num_pos, den)


def as_built(realized: dict[str, dict[str, Any]]) -> tuple[float, dict[str, float]]:
    """(α, estimate keywords) of the board as built, from a realized-figures
    dict: the ideal model with the realized α, g_L, g_H and f_c."""
    r = realized
    return r["alpha"]["realized"], {"g_l": r["g_l"]["realized"], "g_h": r["g_h"]["realized"],
                                     "fc_hz": r["fc"]["realized"]}


def min_damping(d: Design, alpha: float, **est: float) -> float:
    """Smallest damping ratio of the closed-loop poles; −inf if unstable."""
    poles = np.roots(closed_loop_polynomials(d, alpha, **est)[2])
    if np.any(poles.real >= 0):
        return -math.inf
    return float(np.min(-poles.real / np.abs(poles)))


def alpha_iff_formula(d: Design) -> float:
    """Eq. 23 for the normalised plant: α* = ω_p (ω_z/ω_p)^{3/2}."""
    wp, wz = _w(d.plant.resonance_hz), _w(d.plant.zero_hz)
    return wp * (wz / wp) ** 1.5


def optimal_alpha(d: Design) -> tuple[float, float]:
    """The α that maximises the smallest closed-loop damping ratio (root
    locus, §6), searched around Eq. 23. Returns (alpha, damping_ratio)."""
    from scipy.optimize import minimize_scalar
    a0 = alpha_iff_formula(d)
    res = minimize_scalar(lambda la: -min_damping(d, math.exp(la)),
                          bounds=(math.log(a0 / 20), math.log(a0 * 20)),
                          method="bounded", options={"xatol": 1e-4})
    a = math.exp(res.x)
    return a, min_damping(d, a)
