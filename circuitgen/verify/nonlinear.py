"""The paper's nonlinear tests on the generated board (Figs. 16 and 17),
when the design has ``[plant.hysteresis]`` or ``[plant.creep]``.

Hysteresis: a 10 Hz sine ramped to 150 V p-p of actuator voltage; the
largest deviation of the displacement from its best straight line against
the input, in % of the range (as the paper measures it). Creep: a 196 V
step held 50 s (half of a 100 s square); the drift from 50 ms after the
step to the end, in % of the p-p displacement. Open loop (DRIVE driven) and
closed loop (REF driven), each simulated by ngspice with the actuator's
Bouc–Wen hysteresis and creep ladder (:mod:`circuitgen.sim.nonlinear`).

The closed-loop residuals are INFO rows beside the paper's figures. What
sets them (docs/nonlinear.md): for the hysteresis, the loop's phase lag at
10 Hz (REF → d lags by ≈ ω/α plus the force sensor's high-pass through F_H,
and a lag reads as a loop of width 50·sin φ % of the range) and the
hysteresis left by the sensitivity function |S| ≈ ω/α at its harmonics; for
the creep, the force sensor's high-pass, f_hp/f_c of the step, which decays
with 1/(2π f_hp) = 3 s after the step (the creep itself the loop removes).
"""

from __future__ import annotations

from circuitgen.io.readback import BuiltBoard
from circuitgen.model.figures import FIGURES
from circuitgen.sim.actuator import creep_pct, hysteresis_pct
from circuitgen.sim.results import Results
from circuitgen.verify.checks import VerifyResult

__all__ = ["NONLINEAR_PAPER", "nonlinear_checks"]

#: the paper's figures of the nonlinear tests, %, and where each is reported
#: (the vocabulary's paper.<key>): Fig. 16 (8.5 % → 0.46 %), Fig. 17 (9.7 % →
#: not detectable)
NONLINEAR_PAPER: dict[str, tuple[float, str]] = {
    k: (float(FIGURES[f"paper.{k}"].paper or 0.0), FIGURES[f"paper.{k}"].source)
    for k in ("hysteresis_ol_pct", "hysteresis_cl_pct", "creep_ol_pct", "creep_cl_pct")}


def nonlinear_checks(board: BuiltBoard, res: VerifyResult, sim: Results | None = None) -> None:
    """Add ``paper.hysteresis_ol_pct`` … ``paper.creep_cl_pct`` (INFO, %) for
    the tests the design asks for; nothing when it has neither table. The
    traces are those ``simulate`` put in ``sim`` as ``nonlinear_<deck>``
    (signals ``d`` in m and ``u``, the input in V)."""
    p = board.design.plant
    if (p.hysteresis is None and p.creep is None) or sim is None:
        return
    # simulated with every other deck (sim.simulate.build_decks)
    tr = {k[len("nonlinear_"):]: (v.t, v["d"], v.signals.get("u"))
          for k, v in sim.traces.items() if k.startswith("nonlinear_")}
    why = {
        "hysteresis_ol_pct": "Bouc–Wen hysteresis of the actuator, [plant.hysteresis]",
        "hysteresis_cl_pct": "the loop's phase lag at 10 Hz (≈ ω/α and the force sensor's "
                             "high-pass through F_H) and the hysteresis left by |S| ≈ ω/α at its "
                             "harmonics: docs/nonlinear.md",
        "creep_ol_pct": "creep ladder of the actuator, [plant.creep]",
        "creep_cl_pct": "not creep (the loop removes it) but the force sensor's high-pass: "
                        "f_hp/f_c of the step, decaying in 1/(2π f_hp) after it; the paper: "
                        "not detectable",
    }
    figs: dict[str, float] = {}
    for tag in ("open", "closed"):
        kind = "ol" if tag == "open" else "cl"
        if f"hysteresis_{tag}" in tr:
            t, d, u = tr[f"hysteresis_{tag}"]
            if u is not None:
                figs[f"hysteresis_{kind}_pct"] = hysteresis_pct(t, d, u)
        if f"creep_{tag}" in tr:
            t, d, _ = tr[f"creep_{tag}"]
            figs[f"creep_{kind}_pct"] = creep_pct(t, d)
    res.figures["nonlinear"] = dict(figs)
    for key, v in figs.items():
        pv, _src = NONLINEAR_PAPER[key]
        res.add(f"paper.{key}", v, pv, reference=pv, why=why[key])
