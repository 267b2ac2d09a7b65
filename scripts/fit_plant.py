#!/usr/bin/env python3
"""Fit the single-mode plant to all the paper's figures at once.

Fleming & Leang (2010) report, for α = 7700 1/s and f_c = 10 Hz:

==============================================  =========  ============
figure                                          value      source
==============================================  =========  ============
open-loop resonance                             2.4 kHz    §2, §6
resonance damped by                             33 dB      §6, Fig. 12
closed-loop bandwidth (REF → d)                 1.8 kHz    §6, Fig. 12
closed-loop damping ratio (root locus)          0.557      Fig. 13
130 Hz triangle, closed loop: p-p / RMS          6.7/1.9 nm Fig. 15
130 Hz triangle, open loop: p-p / RMS            45/10 nm   Fig. 15
DC gain DRIVE → d                               0.72 µm/V  Fig. 16
==============================================  =========  ============

Free parameters: ``plant.resonance_hz``, ``plant.zero_hz`` and
``plant.damping_ratio`` (ζ); ``--kappa`` adds a loop-gain scale κ
(α_eff = κ · 7700 1/s). The HV pole (22 kHz) is kept. The DC gain enters no
normalised figure: it is set from Fig. 16 and Fig. 17's value is reported.

The cost is ½ Σ r², with r = (model − paper)/σ for the four loop figures
(σ = 50 Hz, 0.5 dB, 50 Hz, 0.05) and, for the four triangle figures, a
one-sided r = max(0, model − paper)/σ with σ = 10 % of the paper's figure:
the paper's triangles include hysteresis and sensor noise, which a linear
model does not have, so its deviation may lie below the measurement but
should not lie above it. See docs/plant-fit.md.

Run from the project root::

    python scripts/fit_plant.py            # the fits and the residual tables (≈ 3 min)
    python scripts/fit_plant.py --quick    # the recommended fit only
"""

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import control
import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from circuitgen.model import ideal
from circuitgen.analysis import response as metrics  # noqa: E402
from circuitgen.model.design import Design  # noqa: E402
from circuitgen.model.figures import FIGURES as VOCABULARY  # noqa: E402
from circuitgen.verify.loop import deviation, tri_wave  # noqa: E402


def _paper(key, scale=1.0):
    """The paper's figure of the figures' vocabulary's paper.<key>, × scale."""
    return VOCABULARY[f"paper.{key}"].paper * scale


ALPHA = VOCABULARY["stages.alpha"].paper  # 1/s, Fig. 13
FC_HZ = 10.0            # Hz, §5
TRI_HZ, TRI_AMP_M = 130.0, 300e-9      # Fig. 15: 130 Hz, 600 nm p-p
#: (name, unit, paper, σ, one-sided)
FIGURES = (
    ("resonance", "Hz", _paper("resonance_hz"), 50.0, False),
    ("damping (peak)", "dB", _paper("damping_db"), 0.5, False),
    ("bandwidth", "Hz", _paper("bandwidth_hz"), 50.0, False),
    ("damping ratio", "", _paper("damping_ratio"), 0.05, False),
    ("triangle CL p-p", "nm", _paper("tri_cl_pp_m", 1e9), 0.67, True),
    ("triangle CL RMS", "nm", _paper("tri_cl_rms_m", 1e9), 0.19, True),
    ("triangle OL p-p", "nm", _paper("tri_ol_pp_m", 1e9), 4.5, True),
    ("triangle OL RMS", "nm", _paper("tri_ol_rms_m", 1e9), 1.0, True),
)
TARGET = np.array([f[2] for f in FIGURES])
SIGMA = np.array([f[3] for f in FIGURES])
ONE_SIDED = np.array([f[4] for f in FIGURES])
#: DC gain DRIVE → d, m/V: Fig. 16 (5.4 µm at 150 V p-p, ×20 amplifier) and Fig. 17
DC_FIG16, DC_FIG17 = 0.72e-6, 0.59e-6


def design(fp_hz, fz_hz, zeta, dc=DC_FIG16):
    base = Design(alpha=ALPHA, fc_hz=FC_HZ)
    return replace(base, plant=replace(base.plant, resonance_hz=fp_hz, zero_hz=fz_hz,
                                       damping_ratio=zeta, dc_gain_m_per_v=dc))


def triangles(d, alpha):
    """Fig. 15 deviations (p-p, RMS, nm) of the closed and open loop, by
    python-control on the ideal model, as verify computes them."""
    per = 1 / TRI_HZ
    out = []
    for closed, n in ((True, 2), (False, 4)):
        sysd = ideal.closed_loop(d, alpha)[0] if closed else ideal.plant_displacement(d)
        lag = -float(np.angle(ideal.response(sysd, [TRI_HZ])[0])) / (2 * np.pi * TRI_HZ)
        tt = np.linspace(0, n * per, 2000 * n + 1)
        u = tri_wave(tt, TRI_AMP_M / d.plant.dc_gain_m_per_v, TRI_HZ)
        y = np.asarray(control.forced_response(sysd, tt, u).outputs)
        pp, rms = deviation(tt, y, per, lag)
        out += [float(pp) * 1e9, float(rms) * 1e9]
    return out


def figures(d, alpha=ALPHA):
    """The eight figures of a design at integrator gain ``alpha``."""
    m = metrics.loop_metrics(d, alpha)
    return np.array([m.resonance_hz, m.damping_peak_db, m.bandwidth_hz,
                     m.min_damping_ratio] + triangles(d, alpha))


def residuals(figs, sigma=SIGMA):
    r = (figs - TARGET) / sigma
    return np.where(ONE_SIDED, np.maximum(r, 0.0), r)


def _params(x):
    """x = (ln f_p, logit(f_z/f_p), ln ζ[, ln κ]) → (f_p, f_z, ζ[, κ])."""
    fp = math.exp(x[0])
    return (fp, fp / (1.0 + math.exp(-x[1])), math.exp(x[2])) + tuple(np.exp(x[3:]))


def _x(fp, fz, zeta, *kappa):
    r = fz / fp
    return np.array([math.log(fp), math.log(r / (1 - r)), math.log(zeta)]
                    + [math.log(k) for k in kappa])


def fit(sigma=SIGMA, kappa=False, starts=((2424, 1229, 0.0084), (2600, 1400, 0.012),
                                          (3000, 1500, 0.02))):
    """Weighted least squares from a few starts; returns (params, figures, cost)."""
    def fun(x):
        p = _params(x)
        a = ALPHA * (p[3] if kappa else 1.0)
        return residuals(figures(design(*p[:3]), a), sigma)
    best = None
    for s in starts:
        x0 = _x(*s, *((0.75,) if kappa else ()))
        res = least_squares(fun, x0, diff_step=1e-3, xtol=1e-10, ftol=1e-10, gtol=1e-10)
        if best is None or res.cost < best.cost:
            best = res
    p = _params(best.x)
    return p, figures(design(*p[:3]), ALPHA * (p[3] if kappa else 1.0)), best.cost


def _rounded(p):
    return tuple(float(f"{v:.4g}") for v in p)


def table(columns):
    """Markdown residual table: columns = [(title, figures)]."""
    head = "| figure | paper | σ | " + " | ".join(t for t, _ in columns) + " |"
    lines = [head, "|" + "---|" * (3 + len(columns))]
    for i, (name, unit, paper, sig, one) in enumerate(FIGURES):
        cells = []
        for _, f in columns:
            r = residuals(f)[i]
            cells.append(f"{f[i]:.4g} ({r:+.2f})")
        s = f"{sig:g}" + (" (upper)" if one else "")
        lines.append(f"| {name}{' (' + unit + ')' if unit else ''} | {paper:g} | {s} | "
                     + " | ".join(cells) + " |")
    lines.append("| cost ½Σr² | | | " + " | ".join(
        f"{0.5 * float(np.sum(residuals(f) ** 2)):.3g}" for _, f in columns) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="recommended fit only")
    args = ap.parse_args(argv)

    print(f"Single-mode plant at α = {ALPHA:g} 1/s, f_c = {FC_HZ:g} Hz, HV pole 22 kHz, "
          f"DC gain {DC_FIG16 * 1e6:g} µm/V (Fig. 16; Fig. 17: {DC_FIG17 * 1e6:g} µm/V, "
          f"{100 * (DC_FIG16 / DC_FIG17 - 1):+.0f} % from the chosen value)")
    p, _, cost = fit()
    rec = _rounded(p)
    d = design(*rec)
    f_rec = figures(d)
    a_opt, xi_opt = ideal.optimal_alpha(d)
    print("\n## Recommended: all eight figures, κ = 1 (rounded to 4 significant figures)")
    print(f"   resonance_hz = {rec[0]}, zero_hz = {rec[1]}, damping_ratio = {rec[2]}, "
          f"dc_gain_m_per_v = {DC_FIG16:g}  (cost {cost:.4g} before rounding)")
    print(f"   its root-locus optimum: α* = {a_opt:.4g} 1/s, ξ = {xi_opt:.4f}")
    cols = [("recommended", f_rec)]
    if not args.quick:
        old = figures(design(2424.0, 1229.0, 0.008394))
        cols.insert(0, ("previous default (2424, 1229, 0.008394)", old))
        q, _, c = fit(kappa=True)
        qr = _rounded(q)
        f_k = figures(design(*qr[:3]), ALPHA * qr[3])
        print(f"\n## Loop gain also free: resonance_hz = {qr[0]}, zero_hz = {qr[1]}, "
              f"damping_ratio = {qr[2]}, κ = {qr[3]} (α_eff = {ALPHA * qr[3]:.4g} 1/s), "
              f"cost {c:.4g}")
        cols.append((f"κ = {qr[3]:g} ({qr[0]:g}, {qr[1]:g}, {qr[2]:g})", f_k))
        q2, _, c2 = fit(sigma=SIGMA * np.array([1, 1, 1, 1e3, 1, 1, 1, 1]))
        q2r = _rounded(q2)
        print(f"\n## Without the damping ratio (σ_ξ × 1000): resonance_hz = {q2r[0]}, "
              f"zero_hz = {q2r[1]}, damping_ratio = {q2r[2]}, cost {c2:.4g}")
        cols.append((f"no ξ term ({q2r[0]:g}, {q2r[1]:g}, {q2r[2]:g})", figures(design(*q2r))))
    print("\n## Residual table (figure, residual r in σ)\n")
    print(table(cols))
    m = metrics.loop_metrics(d, ALPHA)
    print("\n## Recommended plant, rounded values, at α = 7700 1/s (circuitgen.metrics)")
    for k, v in m.as_dict().items():
        print(f"   {k:<28} {v:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
