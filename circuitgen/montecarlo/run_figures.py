"""The figures of one Monte Carlo run, by the definitions verify uses, and
the [spec] requirements they are held to.

From ngspice (the run's closed loop REF→d, the plant's DRIVE→d): the
closed-loop −3 dB bandwidth and the damping of the resonance
(:func:`circuitgen.analysis.response.response_metrics`) and the smallest
damping ratio (:func:`circuitgen.analysis.response.dominant_fit`). From the
run's values: α, f_c, g_H, g_L (:func:`circuitgen.analysis.realized.realized_figures`)
and the path mismatch. From the model of the board as built (its α, f_c,
g_L, g_H; :func:`circuitgen.model.ideal.closed_loop_polynomials`): the
closed-loop poles (stability), the 6σ position noise (the part figures of
:mod:`circuitgen.analysis.noise_budget` through the loop, which verify
checks against ngspice ``.noise`` within 5 %), the 130 Hz triangle's
tracking error and the step's 2 % settling time (verify checks the model's
triangle against ngspice within 5 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circuitgen.analysis.noise_budget import pos_noise_densities, rms_of_psd, strain_white_input_v
from circuitgen.analysis.realized import Realized
from circuitgen.analysis.response import deviation, dominant_fit, response_metrics, tri_wave
from circuitgen.model import ideal
from circuitgen.model.circuit import Circuit
from circuitgen.model.design import Design
from circuitgen.model.figures import Figure, figure, montecarlo_figures
from circuitgen.sim.verification_decks import STEP_T0, TRI_HZ, TRI_PERIODS, TRI_PP_M, step_end_s
from circuitgen.synth.channel import realized_as_designed

# python-control is imported inside the functions that use it: with scipy.signal and
# matplotlib it takes about a second, which `circuitgen --help`, a build without
# verify and a worker process need not pay
__all__ = ["RUN_FIGURES", "requirements", "spec_limits", "as_built_figures", "loop_figures",
           "OP_HEADROOM_MIN_V"]

#: the figures of one run, {key as montecarlo.json names it: Figure}: the
#: figures' vocabulary's montecarlo.<key> (unit, label, kind: the worst
#: case's direction, and the [spec] key that limits it)
RUN_FIGURES: dict[str, Figure] = montecarlo_figures()

#: verify's limit on the operating point's headroom (loop.op_headroom_v): an
#: amplifier closer to its rail is latched, and the run's figures are not a
#: working board's
OP_HEADROOM_MIN_V: float = figure("loop.op_headroom_v").default_limit


def spec_limits(design: Design) -> tuple[dict[str, tuple[str, float]], bool]:
    """The requirements the runs are held to: {spec key: (kind, limit)} and
    whether they are the design file's (True) or, none being set, the
    paper's defaults (False). The [spec] keys are those that limit a run's
    figure (not the circuit's noise share): the design file's in its order,
    or every one in the order of Spec."""
    limited = {f.spec_key for f in RUN_FIGURES.values() if f.spec_key}
    ordered = [fd.name for fd in fields(design.spec) if fd.name in limited]
    keys = [k for k in design.spec_required if k in limited]
    user = bool(keys)
    if not user:
        keys = ordered
    return {k: (figure(f"spec.{k}").kind, float(getattr(design.spec, k))) for k in keys}, user


def requirements(figures: dict[str, float],
                 limits: dict[str, tuple[str, float]]) -> dict[str, bool]:
    """{spec key: held} for one run's figures, 'stable' (closed-loop poles
    in the left half plane) and 'op_headroom' (no amplifier latched at the
    operating point, verify's limit)."""
    out = {"stable": bool(figures["max_pole_real"] < 0),
           "op_headroom": bool(figures["op_headroom_v"] >= OP_HEADROOM_MIN_V)}
    for k, (kind, lim) in limits.items():
        v = figures[k]
        out[k] = bool(np.isfinite(v) and (v <= lim if kind == "max" else v >= lim))
    return out


def as_built_figures(design: Design, circuit: Circuit,
                     alpha_requested: float) -> tuple[Realized, dict[str, float]]:
    """(realized dict, the figures that follow from the values alone)."""
    r = realized_as_designed(design, circuit, alpha_requested)
    s_strain = design.strain.sensitivity_v_per_m * r["g_l"]["realized"]
    s_force = design.force.sensitivity_v_per_m * r["g_h"]["realized"]
    # the strain path's white density at d: as verify's noise.strain_white check
    white = strain_white_input_v(circuit, design.strain.gauge_ohm) / abs(
        design.strain.sensitivity_v_per_m / design.strain.amp_gain)
    return r, {"alpha": r["alpha"]["realized"], "fc_hz": r["fc"]["realized"],
               "g_h": r["g_h"]["realized"], "g_l": r["g_l"]["realized"],
               "path_mismatch": s_strain / s_force - 1, "strain_noise_m_per_rthz": white}


@dataclass(frozen=True)
class _Run:
    """One run's board as the noise budget reads it."""

    design: Design
    circuit: Circuit
    realized: Realized


def loop_figures(design: Design, circuit: Circuit, realized: Realized, f: NDArray[np.float64],
                 h_cl: NDArray[np.complex128], ol_frd: Any) -> dict[str, float]:
    """Loop figures of one run: ``f`` (Hz) and ``h_cl`` (REF→d, m/V) from
    ngspice, ``ol_frd`` the plant's DRIVE→d (FrequencyResponseData)."""
    import control
    a, est = ideal.as_built(realized)
    out: dict[str, float] = {}
    w = 2 * np.pi * f
    m = response_metrics(ol_frd, control.frd(h_cl, w), float(f[0]), float(f[-1]))
    out["bandwidth_hz"] = float(m["bandwidth_hz"])
    out["damping_db"] = float(m["damping_db"])
    # the model as built: ideal.closed_loop's polynomials (python-control's
    # systems are only made for the fit)
    num, _n_pos, den = ideal.closed_loop_polynomials(design, a, **est)
    gcl = control.tf(num, den)
    poles = np.roots(den)
    out["max_pole_real"] = float(poles.real.max())
    try:
        out["damping_ratio"] = float(dominant_fit(f, h_cl, gcl)[0])
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        out["damping_ratio"] = float("nan")
    sp = design.spec
    fg = np.logspace(math.log10(sp.noise_band_min_hz), math.log10(sp.noise_band_max_hz), 4000)
    jw = 2j * np.pi * fg
    t_d = np.abs(np.polyval(num, jw) / np.polyval(den, jw))
    psd = sum(v ** 2 for v in pos_noise_densities(_Run(design, circuit, realized),
                                                   fg).values()) * t_d ** 2
    out["noise_6sigma_m"] = 6 * rms_of_psd(fg, psd)
    # triangle and step on the model (as verify's python-control figures)
    per = 1 / TRI_HZ
    n_per = TRI_PERIODS["triangle_closed"]
    tt = np.linspace(0, n_per * per, int(round(2000 * n_per)) + 1)
    amp = TRI_PP_M / 2 / design.plant.dc_gain_m_per_v
    jw0 = 2j * np.pi * TRI_HZ
    lag = -float(np.angle(np.polyval(num, jw0) / np.polyval(den, jw0))) / (2 * np.pi * TRI_HZ)
    modes = _modes(num, den, poles)
    y = _forced_foh(modes, tt, tri_wave(tt, amp, TRI_HZ))
    out["tracking_pp_m"] = float(deviation(tt, y, per, lag)[0])
    ts = np.arange(0.0, step_end_s(a) - STEP_T0, 5e-6)
    ys = _forced_foh(modes, ts, np.ones_like(ts)) / design.plant.dc_gain_m_per_v
    late = np.where(np.abs(ys - 1) > 0.02)[0]
    out["step_settling_s"] = float(ts[late[-1]]) if len(late) else 0.0
    return out


def _modes(num: NDArray[Any], den: NDArray[Any],
           poles: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any], float]:
    """(λ, residues, D) of a strictly proper SISO system with simple poles:
    y = Σ r_i z_i with z_i' = λ_i z_i + u, r_i = N(λ_i)/D'(λ_i)."""
    r = np.polyval(num, poles) / np.polyval(np.polyder(den), poles)
    return poles, r, 0.0


def _forced_foh(modes: tuple[NDArray[Any], NDArray[Any], float], t: NDArray[Any],
                u: NDArray[Any]) -> NDArray[Any]:
    """Response from rest to ``u`` taken as linear between the samples of the
    uniform grid ``t`` (as python-control's forced_response), mode by mode:
    z[k+1] = e^{λh} z[k] + (g0 − g1) u[k] + g1 u[k+1], exact for that input."""
    from scipy.signal import lfilter        # scipy.signal: 0.8 s of import, for this alone
    lam, r, dd = modes
    h = float(t[1] - t[0])
    x = lam * h
    e = np.exp(x)
    small = np.abs(x) < 1e-3
    g0 = np.where(small, h * (1 + x / 2 + x ** 2 / 6), np.expm1(x) / np.where(small, 1, lam))
    g1 = np.where(small, h * (0.5 + x / 6 + x ** 2 / 24),
                  (np.expm1(x) - x) / np.where(small, 1, lam ** 2 * h))
    y = np.full(len(t), dd) * u
    u = np.asarray(u, dtype=float)
    for i in range(len(lam)):
        v = (g0[i] - g1[i]) * u[:-1] + g1[i] * u[1:]
        z = lfilter([1.0], [1.0, -e[i]], v.astype(complex))
        y[1:] += np.real(r[i] * z)
    return y
