#!/usr/bin/env python3
"""Fit the actuator's hysteresis and creep to Figs. 16 and 17 (open loop).

* Hysteresis (Fig. 16: 8.5 % on a 10 Hz sine ramped to 150 V p-p): Bouc–Wen
  with n = 1 and β = γ = 0.01 1/V (a shape choice: the loop saturates at
  h = a/(β + γ), ≈ 20 V here, within the 150 V range); ``a`` is solved so that
  the largest deviation from the best straight line on the last (full)
  period is 8.5 % of the range, the Bouc–Wen equation integrated in numpy on
  the deck's input, the mechanics quasi-static at 10 Hz.
* Creep (Fig. 17: 9.7 % of the p-p displacement over 50 s after a 196 V
  step): three lags, τ = 1, 10, 100 s, equal weights; ``fraction`` in closed
  form from the lags' step responses and the Bouc–Wen jump of the step,
  h = a/(β+γ)·(1 − e^{−(β+γ)·196 V}), the drift read from 50 ms after it.

    python scripts/fit_nonlinear.py
"""

import math

import numpy as np
from scipy.optimize import brentq

BETA = GAMMA = 0.01
F, PP, PERIODS = 10.0, 150.0, 5
TAUS, T0, T1, V = (1.0, 10.0, 100.0), 0.05, 50.0 - 2e-3, 196.0


def hysteresis_pct(a, n_per=4000):
    t = np.linspace(0, PERIODS / F, PERIODS * n_per + 1)
    v = PP / 2 * np.clip(t * F / (PERIODS - 1), 0, 1) * (1 - np.cos(2 * np.pi * F * t))
    h = np.zeros_like(v)
    for k in range(len(v) - 1):
        dv = v[k + 1] - v[k]
        h[k + 1] = h[k] + a * dv - BETA * abs(dv) * h[k] - GAMMA * dv * abs(h[k])
    sel = t >= (PERIODS - 1) / F
    x, u = (v - h)[sel], v[sel]
    c = np.polyfit(u, x, 1)
    return float(np.max(np.abs(x - np.polyval(c, u))) / (x.max() - x.min()) * 100)


def creep_fraction(a, target=9.7):
    s = BETA + GAMMA
    h = a / s * (1 - math.exp(-s * V))
    s1 = sum(math.exp(-T0 / x) - math.exp(-T1 / x) for x in TAUS) / len(TAUS)
    s2 = sum(1 - math.exp(-T1 / x) for x in TAUS) / len(TAUS)
    r = target / 100
    return r * (V - h) / (V * s1 - r * V * s2)        # drift / p-p = r


def main():
    a = brentq(lambda x: hysteresis_pct(x) - 8.5, 0.2, 0.6, xtol=1e-4)
    fr = creep_fraction(round(a, 2))
    print("[plant.hysteresis]")
    print(f"a = {a:.2f}            # {hysteresis_pct(round(a, 2)):.2f} % (Fig. 16: 8.5 %)")
    print(f"beta_per_v = {BETA}")
    print(f"gamma_per_v = {GAMMA}")
    print("[plant.creep]")
    print(f"fraction = {fr:.3f}     # 9.7 % drift over 50 s (Fig. 17)")
    print("tau_min_s = 1.0\ntau_max_s = 100.0\nsections = 3")


if __name__ == "__main__":
    main()
