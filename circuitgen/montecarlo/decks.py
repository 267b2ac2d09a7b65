"""The ngspice decks of Monte Carlo runs (:mod:`.batch` runs them).

A run is a variant of the board's circuit (``Circuit.with_values``): one
loop, carried as an inline subcircuit and closed through its own copy of
the plant and its sensors (:func:`circuitgen.sim.benches.plant_lines`,
``gauge_lines``), and one more plant alone for the open-loop DRIVE→d
(:func:`batch_deck`). A batch's runs share one loop in one ngspice process,
each run's values set (``alter``) before its own ``.ac`` sweeps
(:func:`sweep_deck`). The sweep is verify's points (``.ac dec 200 1 100k``)
where the figures are read, the window of :func:`ac_window_hz`, and a
tenth of them elsewhere (:func:`run_analyses`). The decks include the
plan's models.lib: the build's, without its noise generators where it is
the build's own (:func:`sweep_models`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from circuitgen.analysis.response import peak_response, response_metrics
from circuitgen.core.errors import CircuitgenError
from circuitgen.core.units import spice_value as sv
from circuitgen.emit.models import models_text
from circuitgen.io.folder import MODELS_FILE
from circuitgen.io.readback import BuiltBoard
from circuitgen.io.spice import CHANNEL, subckt_text
from circuitgen.model import ideal
from circuitgen.model.circuit import Circuit
from circuitgen.model.design import Design
from circuitgen.montecarlo.run_figures import as_built_figures
from circuitgen.montecarlo.sampling import across_supplies
from circuitgen.sim.benches import gauge_lines, instance_line, plant_lines
from circuitgen.sim.deck import Deck
from circuitgen.sim.verification_decks import amplifier_outputs, vector_name

# python-control is imported inside the function that uses it (ac_window_hz):
# with scipy.signal and matplotlib it takes about a second, which a worker
# process need not pay before its first batch
__all__ = ["AC_LOOP", "AC_COARSE", "ANALYSES", "AC_WINDOW_MARGIN", "KEEP_OP", "run_analyses",
           "ac_window_hz", "merged_ac", "amp_outputs", "batch_deck", "sweep_deck",
           "sweep_models", "LOOP_KEY", "run_key", "one_run_deck"]

#: verify's loop_closed sweep: 200 points a decade from 1 Hz to 100 kHz
AC_PER_DECADE, AC_START_HZ, AC_STOP_HZ = 200, 1.0, 1e5
AC_LOOP = f".ac dec {AC_PER_DECADE} {AC_START_HZ:g} {AC_STOP_HZ:g}"
ANALYSES = (".op", AC_LOOP)
#: a run's sweep outside the dense window (every 10th of verify's points:
#: the DC value at 1 Hz, the model comparison up to 20 kHz)
AC_COARSE = f".ac dec {AC_PER_DECADE // 10} {AC_START_HZ:g} {AC_STOP_HZ:g}"
#: the dense window (verify's own points) reaches this factor below the
#: lowest and above the highest frequency verify's extraction reads on the
#: nominal model (ac_window_hz; the runs' parts move them by ≈ 1 %)
AC_WINDOW_MARGIN = 1.25
#: the key of the one loop of a deck (its vectors are x<key>., p<key>_, …_<key>)
LOOP_KEY = "r000"


def run_analyses(window_hz: tuple[float, float] | None) -> tuple[str, ...]:
    """The analyses of one run: ``.op``, then verify's sweep, or its coarse
    tenth and verify's own points in ``window_hz`` (two ``.ac``: one of
    ngspice's sweeps is uniform in log f)."""
    if window_hz is None:
        return ANALYSES
    fa, fb = window_hz
    return (".op", AC_COARSE, f".ac dec {AC_PER_DECADE} {fa:.12g} {fb:.12g}")


def _verify_point(f_hz: float, up: bool) -> float:
    """The point of verify's grid at or just below (above, ``up``) f."""
    k = AC_PER_DECADE * math.log10(f_hz / AC_START_HZ)
    k = math.ceil(k - 1e-9) if up else math.floor(k + 1e-9)
    return AC_START_HZ * 10 ** (k / AC_PER_DECADE)


def ac_window_hz(board: BuiltBoard) -> tuple[float, float]:
    """The dense window of the runs' sweeps: verify's points from the lowest
    to the highest of the nominal model's closed-loop peak, −3 dB point,
    open-loop resonance and the band [f_n/5, 5 f_n] over which ζ of its
    least-damped pair is fitted (:func:`circuitgen.analysis.response.dominant_fit`),
    :data:`AC_WINDOW_MARGIN` beyond: every point verify's extraction reads
    a figure from is verify's own (the coarse points serve the DC value and
    the comparison with the model up to 20 kHz)."""
    import control
    d = board.design
    realized, _ = as_built_figures(d, board.circuit, board.alpha_requested)
    a, est = ideal.as_built(realized)
    num, _n, den = ideal.closed_loop_polynomials(d, a, **est)
    gcl = control.tf(num, den)
    m = response_metrics(ideal.plant_displacement(d), gcl, AC_START_HZ, AC_STOP_HZ)
    poles = np.roots(den)
    pair = poles[np.abs(poles.imag) > 1e-6 * np.abs(poles)]
    f_n = float(np.abs(pair[np.argmin(-pair.real / np.abs(pair))])) / (2 * math.pi)
    fs = [f for f in (m["resonance_hz"], m["bandwidth_hz"], f_n / 5, 5 * f_n,
                      peak_response(gcl, AC_START_HZ, AC_STOP_HZ)[0]) if 0 < f < AC_STOP_HZ]
    return (_verify_point(max(min(fs) / AC_WINDOW_MARGIN, AC_START_HZ), up=False),
            _verify_point(min(max(fs) * AC_WINDOW_MARGIN, AC_STOP_HZ), up=True))


def merged_ac(acs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One sweep of a run's ``.ac`` plots (:func:`run_analyses`): the dense
    window's points, and the coarse ones outside it, by frequency."""
    if len(acs) == 1:
        return acs[0]
    coarse, dense = acs
    fd = np.real(dense["frequency"])
    fc = np.real(coarse["frequency"])
    out = (fc < fd[0] * (1 - 1e-9)) | (fc > fd[-1] * (1 + 1e-9))
    order = np.argsort(np.concatenate([fc[out], fd]), kind="stable")
    return {k: np.concatenate([np.asarray(coarse[k])[out], np.asarray(dense[k])])[order]
            for k in dense if k in coarse}


def run_key(j: int) -> str:
    return f"r{j:03d}"


def _variant_lines(design: Design, circuit: Circuit, key: str) -> list[str]:
    name = f"{CHANNEL}_{key}"
    s = f"_{key}"
    lines = subckt_text(circuit, name, [f"* run {key}"]).rstrip("\n").splitlines()
    lines.append(instance_line(key, circuit.ports, name, s, shared=("VCC", "VEE", "REF")))
    lines += plant_lines(design, drive=f"DRIVE{s}", prefix=f"P{key}_")
    lines.append(f"CSENSE{s} P{key}_VF FSENSE{s} {sv(design.force.capacitance_f)}")
    lines += gauge_lines(design, f"P{key}_D", f"SGP{s}", f"SGN{s}", f"SGEXC{s}", tag=s)
    return lines


def _rename(vec: str, key: str) -> str:
    """A vector of run r0 as the same node of run ``key``."""
    if vec.startswith(f"x{LOOP_KEY}."):
        return f"x{key}." + vec[len(LOOP_KEY) + 2:]
    if vec.startswith(f"p{LOOP_KEY}_"):
        return f"p{key}_" + vec[len(LOOP_KEY) + 2:]
    return re.sub(rf"_{LOOP_KEY}$", f"_{key}", vec)


def amp_outputs(circuit: Circuit, key: str) -> dict[str, str]:
    """{reference: vector} of every amplifier output of run ``key``."""
    return {ref: f"{n.lower()}_{key}" if n.upper() in circuit.ports
            else vector_name(n, circuit.ports, inst=key)
            for ref, n in amplifier_outputs(circuit).items()}


def batch_deck(folder: str | Path, design: Design, circuits: Sequence[Circuit],
               nodeset: dict[str, float] | None = None,
               analyses: Sequence[str] = ANALYSES) -> Deck:
    """The deck of one batch: ``circuits`` (one per run) each in its loop,
    and the plant alone; REF (AC 1) is shared. Saved: each run's
    displacement and amplifier outputs (the operating point's headroom)."""
    v = design.board.supply_v
    # the .op of twenty loops needs more than ngspice's 100 Newton iterations;
    # past them it falls back to gmin and source stepping, which here ended
    # on a wrong operating point (every run's DC offset ≈ 0): allow 5000
    # (1000 was enough before the bridge trim network; with it two of seven
    # 4-run batches of seed 11 fell back)
    #
    # abstol 100 pA (ngspice's default 1 pA): with 1 pA Newton from the
    # nominal point failed for 13 of 1000 runs of seed 1 far from the clamps
    # (e.g. run 327, DRIVE −0.05 V), each then paying gmin stepping in its
    # .op and its .ac (≈ 1.2 s); with 100 pA none; the currents of the loop
    # are µA to mA, and every run's .op is held to its physics (_op_false)
    lines = [".options itl1=5000 abstol=1e-10",
             f"VCC VCC 0 DC {sv(v)}", f"VEE VEE 0 DC {sv(-v)}", "VREF REF 0 DC 0 AC 1",
             "VOL DRIVE_OL 0 DC 0 AC 1"]
    lines += plant_lines(design, drive="DRIVE_OL", prefix="POL_")
    saves = ["v(POL_D)"]
    for j, ckt in enumerate(circuits):
        lines += _variant_lines(design, ckt, run_key(j))
        saves.append(f"v(P{run_key(j)}_D)")
        saves += [f"v({v})" for v in amp_outputs(ckt, run_key(j)).values()]
        lines += _nodeset_lines(nodeset, run_key(j))
    return Deck("mc_batch", "Monte Carlo batch: each run in its loop through its plant",
                [Path(folder) / MODELS_FILE], lines, list(analyses), saves)


def _nodeset_lines(nodeset: dict[str, float] | None, key: str) -> list[str]:
    """``.nodeset`` lines of run ``key`` from a nodeset of run r0's vectors."""
    return [f".nodeset v({_rename(vec, key)})={volts:.12g}"
            for vec, volts in (nodeset or {}).items()]


def one_run_deck(bare: Deck, nodeset: dict[str, float] | None, analyses: Sequence[str],
             saves: list[str] | None = None) -> Deck:
    """``bare`` (:func:`batch_deck` of one run's circuit, no nodeset) with
    ``nodeset`` and ``analyses``: the same deck batch_deck makes of them,
    the run's subcircuit text made once for its several decks (≈ 17 ms of
    Python each, a walked or re-solved run has two)."""
    return replace(bare, lines=[*bare.lines, *_nodeset_lines(nodeset, run_key(0))],
                   analyses=list(analyses), saves=bare.saves if saves is None else saves)


def sweep_models(board: BuiltBoard, text: str) -> str:
    """The models.lib of the runs' decks: the build's ``text`` when it is not
    what the build writes for its design (a library edited by hand is the
    one simulated), else the same library :data:`~circuitgen.emit.models.NOISELESS`:
    the runs run no ``.noise`` (a run's noise is the budget's), and the
    generators are 136 of the reference loop's 312 circuit equations
    (≈ a quarter of a run's ngspice time)."""
    try:
        if text != models_text(board.design):
            return text
    except (OSError, CircuitgenError):       # a vendor's file gone or changed: as it is
        return text
    return models_text(board.design, noise=False)


class _SweepDeck(Deck):
    """One loop, its runs one after another in one ngspice process: before
    each run's ``.ac`` sweeps its values are set (``alter``), so every
    run's operating point is its own circuit's Newton system, as in a deck
    of its own, and the process, the parsing and the models are shared.

    No ``.op`` of its own: with ``.options keepopinfo`` (:data:`KEEP_OP`)
    each ``ac`` writes the operating point it solved and linearized at as
    a plot (``opN`` before ``acN``). Each operating point costs six Newton
    iterations (≈ 7 ms here, the models' load ≈ 1 ms an iteration) and a
    run's ``.op`` was a third one beside its two sweeps' own: about a
    quarter of a run's ngspice time for a point the sweeps solve anyway."""

    alters: list[list[str]]

    def _analysis_plots(self) -> list[tuple[str, list[str]]]:
        out: list[tuple[str, list[str]]] = []
        for n, an in enumerate(self.analyses, start=1):
            if not an.startswith(".ac"):
                raise ValueError(f"a Monte Carlo sweep deck runs .ac only, not {an!r}")
            out.append((an, [f"op{n}", f"ac{n}"]))
        return out

    def _control(self) -> list[str]:
        out = [".control", "set filetype=binary", *self.setup]
        per_run = len(self.analyses) // max(len(self.alters), 1)
        for i, (an, names) in enumerate(self._analysis_plots()):
            if i % per_run == 0:
                out += self.alters[i // per_run]
            out.append(an.lstrip("."))
            op, ac = names                # the sweep is the current plot
            out += [f"write {self.name}.{ac}.raw", f"setplot {op}",
                    f"write {self.name}.{op}.raw"]
        out += ["quit", ".endc"]
        return out


#: each .ac of a sweep deck keeps the operating point it solved as a plot
#: (ngspice's KEEPOPINFO), the run's .op (:class:`_SweepDeck`)
KEEP_OP = ".options keepopinfo"


def _alter(ref: str, kind: str, value: float, key: str) -> str:
    param = "resistance" if kind == "R" else "capacitance"
    return f"alter @{kind.lower()}.x{key}.{ref.lower()}[{param}] = {value:.12g}"


#: {id(base circuit): (it, its nodeset, its batch_deck)}: sweep_deck's loop
_BASE_DECKS: dict[int, tuple[Circuit, dict[str, float] | None, Deck]] = {}


def sweep_deck(folder: str | Path, design: Design, base: Circuit, runs: Sequence[dict[str, float]],
               nodeset: dict[str, float] | None = None,
               analyses: Sequence[str] = ANALYSES) -> Deck:
    """The deck of a batch as one loop (``base``'s) and the plant alone,
    each run's values ``runs`` [{ref: value}] set before its own ``.ac``
    of ``analyses`` (its ``.op`` is each sweep's own, :class:`_SweepDeck`;
    :func:`run_analyses`). Plots op1, ac1, [op2, ac2,] ... a run each."""
    hit = _BASE_DECKS.get(id(base))
    if hit is None or hit[0] is not base or hit[1] != nodeset:
        # the loop's lines are the same for every batch of a plan (its
        # nominal circuit, its nodeset): made once a process, not once a batch
        hit = _BASE_DECKS[id(base)] = (base, nodeset, batch_deck(folder, design, [base], nodeset))
    d0 = replace(hit[2], includes=[Path(folder) / MODELS_FILE])
    comps = {c.ref: c for c in base.components}
    # not the capacitors across the ideal supplies: they move no node (an
    # alter is a command, ≈ 50 µs of ngspice's; 29 of the reference's 82)
    refs = sorted(ref for ref in {ref for vals in runs for ref in vals}
                  if not across_supplies(comps[ref]))
    key = run_key(0)
    sweeps = [a for a in analyses if a != ".op"]
    deck = _SweepDeck(d0.name, "Monte Carlo batch: the runs one after another in one loop",
                      d0.includes, [*d0.lines, KEEP_OP], sweeps * len(runs), d0.saves)
    deck.alters = [[_alter(ref, comps[ref].kind, vals.get(ref, comps[ref].ohms_or_farads), key)
                    for ref in refs] for vals in runs]
    return deck


