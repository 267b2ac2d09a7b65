#!/usr/bin/env python3
"""Fit the single-mode plant to the paper's four closed-loop figures.

Fleming & Leang (2010) report, for α = 7700 1/s and f_c = 10 Hz:

=====================================  =========  =======================
figure                                 value      source
=====================================  =========  =======================
open-loop resonance                    2.4 kHz    §2, abstract, §6
resonance damped by                    33 dB      abstract, §6, Fig. 12
closed-loop bandwidth (REF → d)        1.8 kHz    abstract, §6, Fig. 12
closed-loop damping ratio (root locus) 0.557      Fig. 13
=====================================  =========  =======================

Free parameters: ``plant.resonance_hz`` (ω_p), ``plant.zero_hz`` (ω_z) and
``plant.damping_ratio`` (ζ); the HV amplifier pole (22 kHz) and the DC
gain (1 µm/V) stay as in the design.  The figures are computed by
:mod:`circuitgen.metrics`:

* "resonance" is the peak frequency of the open-loop |DRIVE → d| (the
  natural reading of "resonance frequency 2.4 kHz": ω_p ≈ 2π·2.4 kHz);
* "33 dB" is, by default, the open-loop peak height minus the closed-loop
  peak height, both relative to DC (``--reading at`` uses the closed-loop
  magnitude at the open-loop resonance frequency instead);
* the bandwidth is the half-power frequency of REF → d;
* the damping ratio is the smallest of the closed-loop poles.

Least squares on the errors normalised by σ = (50 Hz, 0.5 dB, 50 Hz, 0.05):
half a unit of the last quoted digit for the three figures measured on the
stage (Fig. 12), and 0.05 for the damping ratio, which is a property of the
authors' identified model (Fig. 13, not printed), not a measurement; see
docs/plant-fit.md for the reasons.

Run from the project root::

    python scripts/fit_plant.py            # recommended fit, alternatives, trade-off
    python scripts/fit_plant.py --quick    # recommended fit only
"""

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, least_squares, minimize_scalar

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from circuitgen import ideal, metrics  # noqa: E402
from circuitgen.design import Design  # noqa: E402

ALPHA = 7700.0          # 1/s, Fig. 13
FC_HZ = 10.0            # Hz, §5
NAMES = ("resonance", "damping", "bandwidth", "damping ratio")
UNITS = ("Hz", "dB", "Hz", "")
TARGET = np.array([2400.0, 33.0, 1800.0, 0.557])
#: recommended normalisation of the errors (see the module docstring)
SIGMA = np.array([50.0, 0.5, 50.0, 0.05])
EXACT = 1e-3            # σ factor that makes a figure an (almost) exact constraint


def design(fp_hz, fz_hz, zeta, base=None):
    base = Design(alpha=ALPHA, fc_hz=FC_HZ) if base is None else base
    return replace(base, plant=replace(base.plant, resonance_hz=fp_hz,
                                       zero_hz=fz_hz, damping_ratio=zeta))


def _params(x):
    """x = (ln f_p, logit(f_z/f_p), ln ζ) → (f_p, f_z, ζ); keeps 0 < f_z < f_p."""
    fp = math.exp(x[0])
    return fp, fp / (1.0 + math.exp(-x[1])), math.exp(x[2])


def _x(fp, fz, zeta):
    r = fz / fp
    return np.array([math.log(fp), math.log(r / (1 - r)), math.log(zeta)])


def figures(d, reading="peak"):
    """The four figures of a design at α = 7700: Hz, dB, Hz, 1."""
    m = metrics.loop_metrics(d, ALPHA)
    damp = m.damping_peak_db if reading == "peak" else m.damping_at_resonance_db
    return np.array([m.resonance_hz, damp, m.bandwidth_hz, m.min_damping_ratio])


def fit(sigma, reading="peak",
        starts=((2400, 1200, 0.01), (3000, 1500, 0.03), (2500, 1250, 0.008))):
    """Weighted least squares from a few starts; returns (params, figures, cost)."""
    best = None
    for s in starts:
        res = least_squares(lambda x: (figures(design(*_params(x)), reading) - TARGET) / sigma,
                            _x(*s), diff_step=1e-3, xtol=1e-12, ftol=1e-12, gtol=1e-12)
        if best is None or res.cost < best.cost:
            best = res
    p = _params(best.x)
    return p, figures(design(*p), reading), best.cost


def _fmt(v, unit):
    if unit == "Hz":
        return f"{v:8.1f} Hz"
    if unit == "dB":
        return f"{v:8.2f} dB"
    return f"{v:11.4f}"


def print_fit(title, p, figs, reading="peak"):
    fp, fz, z = p
    d = design(*p)
    a_opt, xi_opt = ideal.optimal_alpha(d)
    print(f"\n## {title}")
    print(f"   resonance_hz = {fp:.4g} Hz, zero_hz = {fz:.4g} Hz (ω_z/ω_p = {fz / fp:.4f}), "
          f"damping_ratio = {z:.4g}")
    label = "damping (peak)" if reading == "peak" else "damping (at f_r)"
    print(f"   {'figure':<18}{'paper':>14}{'model':>14}{'error':>10}")
    for name, u, t, v in zip(NAMES, UNITS, TARGET, figs):
        name = label if name == "damping" else name
        print(f"   {name:<18}{_fmt(t, u):>14}{_fmt(v, u):>14}{100 * (v / t - 1):>+9.1f}%")
    print(f"   root-locus optimum of this plant: α* = {a_opt:.4g} 1/s "
          f"(ξ = {xi_opt:.4f}); paper: α = 7700 1/s, ξ = 0.557")
    return a_opt, xi_opt


def iff_relations(rec):
    """Why no single mode meets all four figures (Preumont's IFF relations)."""
    print("\n## IFF root-locus relations")
    fp, fz, z = rec
    d = design(*rec)
    a_opt, xi_opt = ideal.optimal_alpha(d)
    print(f"   recommended plant: Preumont ξ_max = (ω_p − ω_z)/(2 ω_z) = {(fp - fz) / (2 * fz):.4f} "
          f"at α* = {ideal.alpha_iff_formula(d):.4g} 1/s; exact model (ζ, HV pole, filters) "
          f"ξ = {xi_opt:.4f} at α* = {a_opt:.4g} 1/s; at α = 7700 1/s ξ = "
          f"{ideal.min_damping(d, ALPHA):.4f}")
    r = 1 + 2 * TARGET[3]                         # ξ_max = (ω_p − ω_z)/(2 ω_z)
    wp = ALPHA * r ** 1.5                          # α* = ω_p (ω_z/ω_p)^{3/2}
    fp, fz = wp / (2 * math.pi), wp / r / (2 * math.pi)
    print(f"   α = 7700 1/s optimal with ξ_max = 0.557 (Eq. 23, Preumont) needs "
          f"ω_p/ω_z = {r:.3f}: f_p = {fp:.4g} Hz, f_z = {fz:.4g} Hz")
    d = design(fp, fz, 0.01)
    m = metrics.loop_metrics(d, ALPHA)
    print(f"   that plant (ζ = 0.01), exact model: resonance {m.resonance_hz:.1f} Hz, "
          f"bandwidth {m.bandwidth_hz:.1f} Hz, ξ(7700) = {m.min_damping_ratio:.4f}")

    def best_xi(zeta, fp_hz=TARGET[0]):
        res = minimize_scalar(
            lambda lf: -ideal.min_damping(design(fp_hz, math.exp(lf), zeta), ALPHA),
            bounds=(math.log(0.3 * fp_hz), math.log(0.9 * fp_hz)), method="bounded",
            options={"xatol": 1e-4})
        return -res.fun, math.exp(res.x)

    xi1, fz1 = best_xi(0.01)
    print(f"   f_p = 2400 Hz, ζ = 0.01: the largest ξ at α = 7700 over all f_z is "
          f"{xi1:.4f} (f_z = {fz1:.4g} Hz)")
    z_need = brentq(lambda z: best_xi(z)[0] - TARGET[3], 0.01, 0.2, xtol=1e-5)
    xi2, fz2 = best_xi(z_need)
    d = design(TARGET[0], fz2, z_need)
    m = metrics.loop_metrics(d, ALPHA)
    print(f"   ξ = 0.557 at f_p = 2400 Hz needs ζ ≥ {z_need:.4f} (f_z = {fz2:.4g} Hz): "
          f"open-loop peak only {m.resonance_peak_db:.2f} dB, damping "
          f"{m.damping_peak_db:.2f} dB (peak) / {m.damping_at_resonance_db:.2f} dB (at f_r), "
          f"bandwidth {m.bandwidth_hz:.1f} Hz")


def loop_gain_free():
    """A fourth free parameter, a loop-gain scale κ (α_eff = κ · 7700 1/s):
    tests whether a different normalisation of the paper's α would reconcile
    the four figures (it does not)."""
    def res(x):
        m = metrics.loop_metrics(design(*_params(x[:3])), ALPHA * math.exp(x[3]))
        f = np.array([m.resonance_hz, m.damping_peak_db, m.bandwidth_hz, m.min_damping_ratio])
        return (f - TARGET) / SIGMA
    r = least_squares(res, np.r_[_x(2400, 1200, 0.01), 0.0], diff_step=1e-3,
                      xtol=1e-12, ftol=1e-12, gtol=1e-12)
    p, kappa = _params(r.x[:3]), math.exp(r.x[3])
    f = res(r.x) * SIGMA + TARGET
    print("\n## Loop gain also free (α_eff = κ · 7700 1/s), recommended σ")
    print(f"   resonance_hz = {p[0]:.4g} Hz, zero_hz = {p[1]:.4g} Hz, damping_ratio = {p[2]:.4g}, "
          f"κ = {kappa:.4f} (α_eff = {kappa * ALPHA:.4g} 1/s)")
    for name, u, t, v in zip(NAMES, UNITS, TARGET, f):
        print(f"   {name:<18}{_fmt(t, u):>14}{_fmt(v, u):>14}{100 * (v / t - 1):>+9.1f}%")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="recommended fit only")
    args = ap.parse_args(argv)

    print("Single-mode plant fit at α = 7700 1/s, f_c = 10 Hz "
          "(HV pole 22 kHz, DC gain 1 µm/V)")
    print("σ (recommended) = 50 Hz, 0.5 dB, 50 Hz, 0.05")
    p, figs, _ = fit(SIGMA)
    a_opt, xi_opt = print_fit("Recommended: weighted least squares, σ = (50 Hz, 0.5 dB, "
                              "50 Hz, 0.05), damping read peak to peak", p, figs)
    rec = p
    if not args.quick:
        e = EXACT
        alternatives = [
            ("Equal relative weights (σ = the targets)", TARGET.copy(), "peak"),
            ("Quoted precision for all four, σ_ξ = 0.0005", np.array([50, 0.5, 50, 0.0005]), "peak"),
            ("Damping ratio and bandwidth exact", SIGMA * [1, 1, e, e], "peak"),
            ("Resonance and 33 dB exact", SIGMA * [e, e, 1, 1], "peak"),
            ("Resonance and damping ratio exact", SIGMA * [e, 1, 1, e], "peak"),
            ("Damping read at f_r, recommended σ", SIGMA, "at"),
            ("Damping read at f_r, damping ratio and bandwidth exact", SIGMA * [1, 1, e, e], "at"),
        ]
        for title, sig, reading in alternatives:
            q, f, _ = fit(sig, reading)
            print_fit(title, q, f, reading)

        print("\n## Trade-off: recommended σ with σ_ξ varied (damping peak to peak)")
        print(f"   {'σ_ξ':>8}{'f_p Hz':>9}{'f_z Hz':>9}{'ζ':>8}{'res Hz':>9}"
              f"{'dB':>7}{'bw Hz':>9}{'ξ':>8}")
        for sx in (0.2, 0.05, 0.02, 0.01, 0.005, 0.002, 0.0005):
            q, f, _ = fit(np.array([50, 0.5, 50, sx]))
            print(f"   {sx:>8g}{q[0]:>9.1f}{q[1]:>9.1f}{q[2]:>8.4f}{f[0]:>9.1f}"
                  f"{f[1]:>7.2f}{f[2]:>9.1f}{f[3]:>8.4f}")
        iff_relations(rec)
        loop_gain_free()

    fp, fz, z = rec
    print("\n## Recommended default plant (4 significant figures)")
    print("   [plant]")
    print(f"   resonance_hz = {float(f'{fp:.4g}')}")
    print(f"   zero_hz = {float(f'{fz:.4g}')}")
    print(f"   damping_ratio = {float(f'{z:.4g}')}")
    d = design(float(f"{fp:.4g}"), float(f"{fz:.4g}"), float(f"{z:.4g}"))
    m = metrics.loop_metrics(d, ALPHA)
    print("   with these rounded values at α = 7700 1/s:")
    for k, v in m.as_dict().items():
        print(f"     {k:<28} {v:.6g}")
    a_opt, xi_opt = ideal.optimal_alpha(d)
    print(f"   its own root-locus optimum: α* = {a_opt:.4g} 1/s, ξ = {xi_opt:.4f} "
          f"(7700/α* = {ALPHA / a_opt:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
