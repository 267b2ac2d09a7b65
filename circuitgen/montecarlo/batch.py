"""A batch of Monte Carlo runs: one ngspice deck, one ``ngspice -b``.

Each run of a batch is a variant of the board's circuit
(``Circuit.with_values``) carried as an inline subcircuit, closing its own
loop through its own copy of the plant and its sensors
(:func:`circuitgen.sim.benches.plant_lines`, ``gauge_lines``); one more plant
alone gives the open-loop DRIVE→d. The analysis is verify's closed-loop
sweep (``.ac dec 200 1 100k``), so the figures are read on verify's grid.

The deck starts Newton from the nominal board's operating point
(``.nodeset`` of every node of every run, from one ngspice ``.op`` of the
nominal circuit made once per Monte Carlo): without it ngspice needs
gmin and source stepping for each loop, four times the whole AC time.
Each run's operating point is still its own circuit's (a nodeset is a
starting guess, released before the solution).

A :class:`Plan` carries the build's files as text, so a worker on another
machine (Dask) needs nothing but the plan.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from circuitgen.analysis.clamp import rests_at_rail
from circuitgen.core.units import spice_value as sv
from circuitgen.io.folder import CHANNEL_FILE, DESIGN_FILE, MODELS_FILE
from circuitgen.io.readback import BuiltBoard, read_build
from circuitgen.io.spice import CHANNEL, subckt_text
from circuitgen.model.circuit import Circuit
from circuitgen.model.design import Design
from circuitgen.model.parts import amplifier
from circuitgen.montecarlo.run_figures import as_built_figures, loop_figures
from circuitgen.sim.benches import UM, gauge_lines, instance_line, plant_lines
from circuitgen.sim.deck import Deck
from circuitgen.sim.runner import Runner
from circuitgen.sim.verification_decks import amplifier_outputs, vector_name

# python-control is imported inside the functions that use it: with scipy.signal and
# matplotlib it takes about a second, which `circuitgen --help`, a build without
# verify and a worker process need not pay
__all__ = ["Plan", "make_plan", "batch_deck", "evaluate_batch", "AC_LOOP", "BATCH_SIZE",
           "Batch", "RunFigures", "amp_outputs"]

#: a batch of runs: [(run index, {ref: value})]
Batch = Sequence[tuple[int, dict[str, float]]]
#: one run's figures: (run index, {figure: value})
RunFigures = tuple[int, dict[str, float]]

AC_LOOP = ".ac dec 200 1 100k"          # verify's loop_closed sweep
ANALYSES = (".op", AC_LOOP)
#: runs per deck (the batches depend on nothing else). Small: the operating
#: point of a deck of loops is solved as one Newton system, and from ten
#: loops up ngspice falls back to gmin and source stepping, which ended on
#: wrong operating points (every DC offset ≈ 0) in four of the first five
#: 20-run batches of seed 1, at 5–8 s a batch; with 1, 2, 4 or 5 loops a
#: deck every one of 100 runs had the offset the bridge gives, at ≈ 28 ms a
#: run (4), 34 ms (1)
BATCH_SIZE = 1
_NODESET_KEY = "r000"


@dataclass(frozen=True)
class Plan:
    """What every batch needs: the build's files (name → text) and the
    nominal operating point {vector name of run r0: volts}."""

    files: dict[str, str]
    nodeset: dict[str, float]


def _key(j: int) -> str:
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
    if vec.startswith(f"x{_NODESET_KEY}."):
        return f"x{key}." + vec[len(_NODESET_KEY) + 2:]
    if vec.startswith(f"p{_NODESET_KEY}_"):
        return f"p{key}_" + vec[len(_NODESET_KEY) + 2:]
    return re.sub(rf"_{_NODESET_KEY}$", f"_{key}", vec)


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
    lines = [".options itl1=5000",
             f"VCC VCC 0 DC {sv(v)}", f"VEE VEE 0 DC {sv(-v)}", "VREF REF 0 DC 0 AC 1",
             "VOL DRIVE_OL 0 DC 0 AC 1"]
    lines += plant_lines(design, drive="DRIVE_OL", prefix="POL_")
    saves = ["v(POL_D)"]
    for j, ckt in enumerate(circuits):
        lines += _variant_lines(design, ckt, _key(j))
        saves.append(f"v(P{_key(j)}_D)")
        saves += [f"v({v})" for v in amp_outputs(ckt, _key(j)).values()]
        for vec, volts in (nodeset or {}).items():
            lines.append(f".nodeset v({_rename(vec, _key(j))})={volts:.12g}")
    return Deck("mc_batch", "Monte Carlo batch: each run in its loop through its plant",
                [Path(folder) / MODELS_FILE], lines, list(analyses), saves)


def _nominal_op(board: BuiltBoard, workdir: str | Path) -> dict[str, float]:
    deck = batch_deck(board.folder, board.design, [board.circuit], analyses=(".op",))
    deck.saves = []
    plots = Runner(workdir, jobs=1).run_all([deck])["mc_batch"]["op"][0]
    # the DRIVE clamps' own nodes are left to Newton: a run whose loop sits
    # near a clamp threshold has that clamp amplifier linear where the
    # nominal has it at its rail, and started from the rail state the
    # operating point of such a run failed (seed 11, run 1: DC offset ≈ 0
    # for −0.70 µm), started from 0 V it converges (all 25 runs of seed 11)
    ckt = board.circuit
    clamp = {c for c in ckt.components if c.role.startswith("clamp_")}
    own = ({n for c in clamp for n in c.nodes}
           - {n for c in ckt.components if c not in clamp for n in c.nodes})
    skip = {f"x{_NODESET_KEY}.{n}".lower() for n in own}
    return {k: float(np.real(x[0])) for k, x in plots.items()
            if not k.startswith("i(") and "#" not in k and k not in skip
            and (k.startswith((f"x{_NODESET_KEY}.", f"p{_NODESET_KEY}_"))
                 or k.endswith(f"_{_NODESET_KEY}"))}


def make_plan(board: BuiltBoard) -> Plan:
    """The Plan of a board read back (one ngspice ``.op`` of the nominal
    circuit)."""
    d = Path(board.folder)
    files = {n: (d / n).read_text(encoding="utf-8") for n in (DESIGN_FILE, CHANNEL_FILE,
                                                              MODELS_FILE)}
    with tempfile.TemporaryDirectory(prefix="circuitgen-mc-") as tmp:
        nodeset = _nominal_op(board, tmp)
    return Plan(files, nodeset)


def _board_of(plan: Plan, tmp: str | Path) -> BuiltBoard:
    for name, text in plan.files.items():
        (Path(tmp) / name).write_text(text, encoding="utf-8")
    return read_build(tmp)


def evaluate_batch(plan: Plan, items: Batch) -> list[RunFigures]:
    """Figures of the runs ``items`` [(index, {ref: value})] of a Plan, in
    one ngspice run: a list of (index, figures)."""
    import control
    with tempfile.TemporaryDirectory(prefix="circuitgen-mc-") as tmp:
        board = _board_of(plan, tmp)
        d, alpha_req = board.design, board.alpha_requested
        circuits = [board.circuit.with_values(vals) for _, vals in items]
        work = Path(tmp) / "decks"
        work.mkdir()
        deck = batch_deck(tmp, d, circuits, plan.nodeset)
        plots = Runner(work, jobs=1).run_all([deck])["mc_batch"]
        op, ac = plots["op"][0], plots["ac"][0]
    f = np.real(ac["frequency"])
    ol = control.frd(ac["pol_d"] * UM, 2 * np.pi * f)
    out: list[RunFigures] = []
    for j, ((index, _), ckt) in enumerate(zip(items, circuits)):
        realized, figs = as_built_figures(d, ckt, alpha_req)
        h_cl = ac[f"p{_key(j)}_d"] * UM          # REF is 1 V AC
        figs.update(loop_figures(d, ckt, realized, f, h_cl, ol))
        figs["dc_displacement_m"] = float(np.real(op[f"p{_key(j)}_d"][0])) * UM
        figs["op_headroom_v"] = min(
            d.board.supply_v - amplifier(ckt[ref].part_name).swing_v
            - abs(float(np.real(op[v][0])))
            for ref, v in amp_outputs(ckt, _key(j)).items() if not rests_at_rail(ckt[ref]))
        out.append((index, figs))
    return out
