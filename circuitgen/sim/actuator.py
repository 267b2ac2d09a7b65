"""The actuator's hysteresis and creep in native ngspice elements, and the
paper's two nonlinear tests (Figs. 16 and 17) as decks.

The actuator acts as if driven by an effective voltage

    V_eff = V_a − h + Σ_i w_i·c_i,

where V_a is the actuator voltage (the HV amplifier's output):

* **hysteresis** h, Bouc–Wen with n = 1 (``[plant.hysteresis]``):
  dh/dt = a·V̇_a − β·|V̇_a|·h − γ·V̇_a·|h|. V̇_a is the current of a 1 µF
  capacitor fed by a copy of V_a (through a 0 V source), and h the voltage
  of a 1 µF capacitor charged by a B current source of 1 µF × that
  expression;
* **creep** (``[plant.creep]``): a ladder of ``sections`` first-order lags
  c_i of V_a (an R–C each, τ_i log-spaced from ``tau_min_s`` to
  ``tau_max_s``), each weighted w_i = ``fraction``/``sections``.

V_eff drives the mechanics and the actuator force in
:func:`circuitgen.sim.benches.plant_lines` (``effective=``), so the strain
gauges and the force sensor see the displacement the hysteresis and creep
produce, as on the stage.

The tests (Fig. 16: a 10 Hz sine ramped to 150 V p-p of actuator voltage;
Fig. 17: a 196 V step held 50 s, half of a 100 s square) run open loop (DRIVE
driven) and closed loop (REF driven, the same volts: REF → d and DRIVE → d
have the same DC gain) on the board of a build folder.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from circuitgen.io.readback import BuiltBoard
from circuitgen.model.design import Creep, Design
from circuitgen.sim.benches import loop_deck, plant_lines
from circuitgen.sim.deck import Deck

__all__ = ["effective_lines", "nonlinear_plant_lines", "nonlinear_decks",
           "hysteresis_pct", "creep_pct", "SINE_HZ", "SINE_PP_V", "SINE_PERIODS",
           "SQUARE_V", "SQUARE_HALF_S", "CREEP_FROM_S"]

SINE_HZ = 10.0              # Fig. 16: 10 Hz
SINE_PP_V = 150.0           # Fig. 16: ramped to 150 V p-p at the actuator
SINE_PERIODS = 5            # ramped over four periods, the fifth at full amplitude
SQUARE_V = 196.0            # Fig. 17: 196 V square
SQUARE_HALF_S = 50.0        # Fig. 17: 100 s period
CREEP_FROM_S = 0.05         # drift read from 50 ms after the step (the ringing gone)
_T_STEP = 1.0               # the step at 1 s
_C = 1e-6                   # the state capacitors, F


def effective_lines(design: Design, act: str = "PACT",
                    prefix: str = "PNL") -> tuple[list[str], str]:
    """(lines, node): the elements that make V_eff from V(``act``), or
    ([], ``act``) when the design has neither hysteresis nor creep."""
    p = design.plant
    if p.hysteresis is None and p.creep is None:
        return [], act
    eff = f"{prefix}EFF"
    lines, terms = [], [f"V({act})"]
    if p.hysteresis is not None:
        hy = p.hysteresis
        lines += [f"* hysteresis (Bouc-Wen, n = 1): a = {hy.a:g}, beta = {hy.beta_per_v:g}/V, "
                  f"gamma = {hy.gamma_per_v:g}/V; V({prefix}H) = h in volts",
                  f"E{prefix}DV {prefix}dv 0 {act} 0 1",
                  f"C{prefix}DV {prefix}dv {prefix}dvs {_C:g}",
                  f"V{prefix}DV {prefix}dvs 0 DC 0",
                  f"B{prefix}H 0 {prefix}H I={hy.a:.8g}*I(V{prefix}DV)"
                  f"-{hy.beta_per_v:.8g}*abs(I(V{prefix}DV))*V({prefix}H)"
                  f"-{hy.gamma_per_v:.8g}*I(V{prefix}DV)*abs(V({prefix}H))",
                  f"C{prefix}H {prefix}H 0 {_C:g}",
                  f"R{prefix}H {prefix}H 0 1e15 noisy=0"]
        terms.append(f"-V({prefix}H)")
    if p.creep is not None:
        cr = p.creep
        n = int(cr.sections)
        w = cr.fraction / n
        lines.append(f"* creep: {n} lags of the actuator voltage, {cr.tau_min_s:g} s to "
                     f"{cr.tau_max_s:g} s, {cr.fraction:g} of it in all")
        for i, tau in enumerate(_taus(cr), start=1):
            lines += [f"R{prefix}C{i} {act} {prefix}c{i} {tau / _C:.8g} noisy=0",
                      f"C{prefix}C{i} {prefix}c{i} 0 {_C:g}"]
            terms.append(f"+{w:.8g}*V({prefix}c{i})")
    lines.append(f"B{prefix}EFF {eff} 0 V={''.join(terms)}")
    return lines, eff


def _taus(cr: Creep) -> list[float]:
    n = int(cr.sections)
    if n == 1:
        return [cr.tau_min_s]
    return list(np.logspace(math.log10(cr.tau_min_s), math.log10(cr.tau_max_s), n))


def nonlinear_plant_lines(design: Design) -> list[str]:
    """The plant of :func:`~circuitgen.sim.benches.plant_lines` with the
    actuator's hysteresis and creep between V_a and the mechanics."""
    extra, eff = effective_lines(design)
    return plant_lines(design, effective=None if eff == "PACT" else eff) + extra


def _sine_pwl(pp_v: float, n_per: int = 200) -> str:
    """PWL of the Fig. 16 sine at DRIVE: (pp/2)·ramp·(1 − cos 2πft), the
    ramp rising over the first SINE_PERIODS − 1 periods."""
    f = SINE_HZ
    t = np.linspace(0, SINE_PERIODS / f, SINE_PERIODS * n_per + 1)
    ramp = np.clip(t * f / (SINE_PERIODS - 1), 0, 1)
    v = pp_v / 2 * ramp * (1 - np.cos(2 * np.pi * f * t))
    return "PWL(" + " ".join(f"{a:.7g} {b:.7g}" for a, b in zip(t, v)) + ")"


def nonlinear_decks(board: BuiltBoard) -> list[Deck]:
    """The decks of the paper's nonlinear tests the design asks for:
    ``hysteresis_open``/``_closed`` with [plant.hysteresis],
    ``creep_open``/``_closed`` with [plant.creep]."""
    d, folder, ports = board.design, board.folder, board.circuit.ports
    plant = nonlinear_plant_lines(d)
    g = d.plant.hv_gain
    decks = []
    if d.plant.hysteresis is not None:
        per = 1 / SINE_HZ
        for closed in (False, True):
            decks.append(loop_deck(
                f"hysteresis_{'closed' if closed else 'open'}",
                f"Fig. 16: {SINE_HZ:g} Hz sine ramped to {SINE_PP_V:g} V p-p at the actuator",
                folder, d, ports, [f".tran 40u {SINE_PERIODS * per:g} 0 40u uic"],
                ref=_sine_pwl(SINE_PP_V / g), closed=closed,
                saves=["v(pd)", "v(ref)" if closed else "v(drive)"], plant=plant))
    if d.plant.creep is not None:
        end = _T_STEP + SQUARE_HALF_S
        for closed in (False, True):
            decks.append(loop_deck(
                f"creep_{'closed' if closed else 'open'}",
                f"Fig. 17: {SQUARE_V:g} V step held {SQUARE_HALF_S:g} s",
                folder, d, ports, [f".tran 1m {end - 1e-3:g} 0 50m uic"],
                ref=f"PULSE(0 {SQUARE_V / g:.7g} {_T_STEP:g} 1m 1m {2 * SQUARE_HALF_S:g} "
                    f"{4 * SQUARE_HALF_S:g})",
                closed=closed, saves=["v(pd)"], plant=plant))
    return decks


def hysteresis_pct(t: NDArray[np.float64], d: NDArray[np.float64],
                   u: NDArray[np.float64]) -> float:
    """The paper's hysteresis figure on the last (full) period of the Fig.
    16 sine: the largest deviation of d from its best straight line against
    the input u, in % of the displacement range."""
    per = 1 / SINE_HZ
    sel = t >= (SINE_PERIODS - 1) * per
    x, y = u[sel], d[sel]
    c = np.polyfit(x, y, 1)
    return float(np.max(np.abs(y - np.polyval(c, x))) / (y.max() - y.min()) * 100)


def creep_pct(t: NDArray[np.float64], d: NDArray[np.float64]) -> float:
    """The paper's creep figure: the drift of d from CREEP_FROM_S after the
    step to the end of the held half period, in % of the p-p displacement."""
    a = np.interp(_T_STEP + CREEP_FROM_S, t, d)
    b = np.interp(_T_STEP + SQUARE_HALF_S - 2e-3, t, d)
    return float(abs(b - a) / (d.max() - d.min()) * 100)
