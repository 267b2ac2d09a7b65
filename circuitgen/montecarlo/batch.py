"""A batch of Monte Carlo runs: one ngspice process (:func:`.decks.sweep_deck`).

Each run of a batch is a variant of the board's circuit in one loop, its
values set before its own sweeps (the decks: :mod:`.decks`). Newton starts
from the nominal board's operating point (``.nodeset`` from one ngspice
``.op`` of the nominal circuit made once per Monte Carlo, :func:`make_plan`).
Each run's operating point is still its own circuit's (a nodeset is a
starting guess, released before the solution), and it is checked against
the run's own physics (:func:`.oppoint.op_false`: its bridge null, or
where its DRIVE clamp holds it). A run whose bridge asks a DRIVE near a
clamp's threshold (:func:`near_clamp`), where Newton from the nominal
point fails, is walked there instead (:func:`_continued`: REF swept by
``.dc`` from inside the threshold to 0, then Newton from its last point).
A run whose point is still not its own is solved from its own transient
start-up (:func:`_resolve`), else its figures are NaN with the reason.

A :class:`Plan` carries the build's files as text, so a worker on another
machine (Dask) needs nothing but the plan.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any
from pathlib import Path

import numpy as np

from circuitgen.analysis.clamp import rests_at_rail
from circuitgen.core.errors import SimulationError
from circuitgen.io.folder import CHANNEL_FILE, DESIGN_FILE, MODELS_FILE
from circuitgen.io.readback import BuiltBoard, read_build
from circuitgen.model.circuit import Circuit
from circuitgen.model.design import Design
from circuitgen.model.parts import amplifier
from circuitgen.montecarlo.criteria import path_mismatch_limit_pct, run_checks
from circuitgen.montecarlo.decks import (AC_COARSE, AC_LOOP, ANALYSES, LOOP_KEY, ac_window_hz,
                                         amp_outputs, batch_deck, merged_ac, one_run_deck,
                                         run_analyses, run_key, sweep_deck, sweep_models)
from circuitgen.montecarlo.oppoint import (CLAMP_NEAR_V, OP_MATCH, bridge_ask_m, bridge_offset_m,
                                           clamp_of, clear_clamps, held_range_m, near_clamp, op_false)
from circuitgen.montecarlo.run_figures import (LOOP_FIGURES, OP_HEADROOM_MIN_V, as_built_figures,
                                               loop_figures)
from circuitgen.sim.benches import UM
from circuitgen.sim.deck import Deck
from circuitgen.sim.runner import Runner
from circuitgen.synth.channel import realized_as_designed
from circuitgen.verify.checks import Check

__all__ = ["Plan", "make_plan", "evaluate_batch", "BATCH_SIZE", "TAIL_BATCH_SIZE", "Batch",
           "RunFigures", "scratch_dir", "walk_start_ref_v",
           # the decks (.decks) and the operating point's physics (.oppoint),
           # as the tests and scripts read them here
           "AC_COARSE", "AC_LOOP", "ANALYSES", "batch_deck", "sweep_deck", "sweep_models",
           "amp_outputs", "OP_MATCH", "CLAMP_NEAR_V", "bridge_offset_m", "held_range_m",
           "near_clamp"]

#: a batch of runs: [(run index, {ref: value})]
Batch = Sequence[tuple[int, dict[str, float]]]
#: one run's figures: (run index, {figure: value}, {figure: why it is NaN}: the
#: figures that could not be extracted cleanly, verify's checks of the run)
RunFigures = tuple[int, dict[str, float], dict[str, str], list[Check]]

#: runs per ngspice process (the batches depend on nothing else): one loop
#: whose values each run sets before its own analyses (sweep_deck), so a
#: run's operating point is its own Newton system. (Several loops in one
#: deck share one Newton system: from ten loops up ngspice fell to gmin and
#: source stepping and ended on wrong points.) The process's start and the
#: parsing, the deck's files and raw files, once a batch, were ≈ 3 ms a run
#: at 16 (ngspice and Python), ≈ 1.5 at 32. The last runs go in batches of
#: TAIL_BATCH_SIZE (montecarlo._batches), so that the workers end together
BATCH_SIZE = 32
TAIL_BATCH_SIZE = 8


@dataclass(frozen=True)
class Plan:
    """What every batch needs: the build's files (name → text) and the
    nominal operating point {vector name of run r0: volts}."""

    files: dict[str, str]
    nodeset: dict[str, float]
    mismatch_limit_pct: float = math.nan
    #: (f_a, f_b) Hz, points of verify's grid: each run's .ac is verify's
    #: 200 a decade between them, 20 a decade elsewhere
    #: (:func:`run_analyses`); None: verify's whole grid
    ac_window_hz: tuple[float, float] | None = None


#: the nominal .op without gmin stepping first: Newton from zero fails on
#: the reference design, then ngspice's dynamic and true gmin stepping both
#: fail (0.9 s of CPU) before source stepping finds the point; with
#: gminsteps=0 the same source stepping finds the same point (every node
#: equal to the last bit) in 0.3 s. Should it fail, the .op runs again with
#: ngspice's whole sequence. The point only starts each run's Newton
#: (a nodeset); each run's own point is held to its physics (_op_false)
NOMINAL_OP_FIRST = ".options gminsteps=0"


def _nominal_op(board: BuiltBoard, models_dir: str | Path,
                workdir: str | Path) -> dict[str, float]:
    """The nominal board's operating point {vector of run r0: volts}, its
    decks including ``models_dir``'s models.lib (the plan's)."""
    deck = batch_deck(models_dir, board.design, [board.circuit], analyses=(".op",))
    deck.saves = []
    plots: dict[str, Any] | None = None
    try:
        first = replace(deck, lines=[*deck.lines, NOMINAL_OP_FIRST])
        (Path(workdir) / "first").mkdir()
        plots = Runner(Path(workdir) / "first", jobs=1).run_all([first])["mc_batch"]["op"][0]
    except SimulationError:
        plots = None
    if plots is None:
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
    skip = {f"x{LOOP_KEY}.{n}".lower() for n in own}
    return {k: float(np.real(x[0])) for k, x in plots.items()
            if not k.startswith("i(") and "#" not in k and k not in skip
            and (k.startswith((f"x{LOOP_KEY}.", f"p{LOOP_KEY}_"))
                 or k.endswith(f"_{LOOP_KEY}"))}


def make_plan(board: BuiltBoard) -> Plan:
    """The Plan of a board read back (one ngspice ``.op`` of the nominal
    circuit)."""
    d = Path(board.folder)
    files = {n: (d / n).read_text(encoding="utf-8") for n in (DESIGN_FILE, CHANNEL_FILE,
                                                              MODELS_FILE)}
    files[MODELS_FILE] = sweep_models(board, files[MODELS_FILE])
    with tempfile.TemporaryDirectory(prefix="circuitgen-mc-") as tmp:
        (Path(tmp) / MODELS_FILE).write_text(files[MODELS_FILE], encoding="utf-8")
        (Path(tmp) / "op").mkdir()
        nodeset = _nominal_op(board, tmp, Path(tmp) / "op")
    # this process's board is the plan's: the worker processes forked from
    # it later (ProcessPoolExecutor on Linux) read nothing back (≈ 0.4 s each)
    _BOARDS.setdefault(_files_key(files), board)
    return Plan(files, nodeset, path_mismatch_limit_pct(board), ac_window_hz(board))


def _files_key(files: dict[str, str]) -> int:
    return hash(tuple(sorted(files.items())))


#: the board of each plan this process has read back, by its files: a
#: worker reads it once, not once a batch (read_build's realized figures
#: cost ≈ 0.2 s, 12 ms a run of a 16-run batch)
_BOARDS: dict[int, BuiltBoard] = {}


def _board_of(plan: Plan, tmp: str | Path) -> BuiltBoard:
    """The plan's board read back (once a process), its files written into
    ``tmp`` (the decks include models.lib from there)."""
    for name, text in plan.files.items():
        (Path(tmp) / name).write_text(text, encoding="utf-8")
    key = _files_key(plan.files)
    board = _BOARDS.get(key)
    if board is None:
        board = _BOARDS[key] = read_build(tmp)
    return board


#: the re-solve of a run whose operating point is not its own: ngspice's
#: transient operating point from rest (no Newton, gmin or source stepping)
#: for this many time constants 1/(2π f_c) of the run's complementary
#: filter, then Newton from there (a .nodeset of every node). Run 95 of
#: seed 1, held by the lower clamp 0.09 V past its threshold: Newton from
#: the nominal point, gmin and source stepping fail, and ngspice's own
#: fallback, a 10 µs transient, ends on the point at rest (d ≈ 0, the clamp
#: at its rail); after 10 ms of transient Newton still fails, after 30,
#: 50 or 100 ms it converges to the held point (d = −0.7852 µm, DRIVE
#: −1.091 V, V(A) = V(pos_l), the filter at DC)
RESOLVE_TIME_CONSTANTS = 5.0
RESOLVE_STEP_S = 20e-6


def _resolve(tmp: Path, design: Design, ckt: Circuit, fc_hz: float, name: str,
             analyses: Sequence[str] = ANALYSES) -> tuple[dict[str, Any], dict[str, Any]]:
    """(.op, .ac) of one run in a deck of its own, Newton from its own
    transient start-up (:data:`RESOLVE_TIME_CONSTANTS`)."""
    t_stop = RESOLVE_TIME_CONSTANTS / (2 * math.pi * fc_hz)
    bare = batch_deck(tmp, design, [ckt], analyses=(".op",))
    start = replace(bare, saves=[], setup=[f"optran 0 0 0 {RESOLVE_STEP_S:.6g} {t_stop:.6g} 0"])
    work = tmp / name
    work.mkdir()
    op0 = Runner(work / "start", jobs=1).run_all([start])["mc_batch"]["op"][0]
    return _newton_from(work / "newton", bare, _node_values(op0, -1), analyses)


def _node_values(plot: dict[str, Any], i: int) -> dict[str, float]:
    """{vector: volts} of every node of a plot's point ``i``."""
    return {k: float(np.real(x[i])) for k, x in plot.items()
            if not k.startswith("i(") and "#" not in k and k != "v-sweep"}


def _newton_from(work: Path, bare: Deck, nodeset: dict[str, float],
                 analyses: Sequence[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(.op, .ac merged) of one run in a deck of its own in ``work`` (its
    ``bare`` deck, :func:`one_run_deck`), Newton from ``nodeset`` (every node)."""
    one = Runner(work, jobs=1).run_all([one_run_deck(bare, nodeset, analyses)])["mc_batch"]
    return one["op"][0], merged_ac(one["ac"])


#: the step of REF in the continuation of :func:`_continued`, V
CONTINUATION_STEP_V = 0.01
#: where the continuation starts: the DRIVE the run's loop asks this far
#: inside the clamp's threshold on its side, V (swept from the nominal point,
#: Newton converged for every run of 1000 of seed 1 whose ask was more than
#: 0.12 V inside; CLAMP_NEAR_V = 0.2 V leaves them out of the sweep), not at
#: the stage's rest (REF = −ask, DRIVE 0): a run asking −0.94 V of a −1.07 V
#: threshold walks 17 steps, not 94
WALK_START_INSIDE_V = 0.3


def walk_start_ref_v(design: Design, ckt: Circuit) -> float:
    """REF (V) where :func:`_continued`'s walk starts: the run's ask, moved
    to :data:`WALK_START_INSIDE_V` inside the threshold of the clamp it is
    near, or to DRIVE 0 when that is nearer."""
    ask = (bridge_ask_m(design, ckt) or 0.0) / design.plant.dc_gain_m_per_v
    cf = clamp_of(design, ckt)
    if cf is None:
        return -ask
    lo, hi = (v * cf.get("iso_gain", 1.0) for v in cf["window_v"])
    start = lo + WALK_START_INSIDE_V if ask < (lo + hi) / 2 else hi - WALK_START_INSIDE_V
    ref = start - ask
    return ref if abs(ref) < abs(ask) else -ask


def _continued(tmp: Path, plan: Plan, design: Design, ckt: Circuit,
               name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """(.op, .ac) of one run by continuation: its loop with REF where the
    DRIVE it asks is :data:`WALK_START_INSIDE_V` inside the clamp's threshold
    on its side (:func:`walk_start_ref_v`: the clamps at rest, Newton from the
    nominal point converges), swept by ngspice's ``.dc`` to REF = 0 in
    :data:`CONTINUATION_STEP_V` steps (each point from the last: the loop
    walks into its clamp as a board would), then Newton from that last
    point in a deck of its own."""
    ref0 = walk_start_ref_v(design, ckt)
    n = max(2, math.ceil(abs(ref0) / CONTINUATION_STEP_V))
    work = tmp / name
    work.mkdir()
    bare = batch_deck(tmp, design, [ckt])
    walk = one_run_deck(bare, plan.nodeset, (f".dc VREF {ref0:.9g} 0 {-ref0 / n:.9g}",), saves=[])
    dc = Runner(work / "walk", jobs=1).run_all([walk])["mc_batch"]["dc"][0]
    return _newton_from(work / "newton", bare, _node_values(dc, -1),
                        run_analyses(plan.ac_window_hz))


#: a batch's folder (its deck, ≈ 4 MB of raw files, read once and deleted)
#: goes to this memory file system when it is there, writable and has room
#: (not when TMPDIR says where): on the loaded 2-core machine creating and
#: removing the folders on disk took ≈ 3 ms each
SCRATCH_FS, SCRATCH_MIN_FREE = "/dev/shm", 256 * 2 ** 20


def scratch_dir() -> str | None:
    """Where a batch's temporary folder goes: :data:`SCRATCH_FS`, or None
    (tempfile's own choice)."""
    if os.environ.get("TMPDIR") or not os.path.isdir(SCRATCH_FS) \
            or not os.access(SCRATCH_FS, os.W_OK | os.X_OK):
        return None
    try:
        st = os.statvfs(SCRATCH_FS)
    except OSError:
        return None
    return SCRATCH_FS if st.f_bavail * st.f_frsize >= SCRATCH_MIN_FREE else None


def evaluate_batch(plan: Plan, items: Batch) -> list[RunFigures]:
    """Figures of the runs ``items`` [(index, {ref: value})] of a Plan, one
    ngspice process for the batch (:func:`sweep_deck`): a list of (index,
    figures, {figure: why it is NaN}, verify's checks). A run near a DRIVE
    clamp (:func:`near_clamp`) is solved by continuation instead
    (:func:`_continued`); a run whose operating point is not its own
    (:func:`_op_false`: its bridge null, or where the DRIVE clamp holds it)
    is solved by continuation, then from its own transient start-up
    (:func:`_resolve`); if it is still not, its figures are NaN with the
    reason."""
    try:
        return _evaluate(plan, items)
    finally:
        clear_clamps()


def _evaluate(plan: Plan, items: Batch) -> list[RunFigures]:
    analyses = run_analyses(plan.ac_window_hz)
    n_ac = sum(a.startswith(".ac") for a in analyses)
    with tempfile.TemporaryDirectory(prefix="circuitgen-mc-", dir=scratch_dir()) as tmp:
        board = _board_of(plan, tmp)
        d = board.design
        circuits = [board.circuit.with_values(vals) for _, vals in items]
        near = {j for j, ckt in enumerate(circuits) if near_clamp(d, ckt)}
        swept = [j for j in range(len(items)) if j not in near]
        solved: dict[int, tuple[dict[str, Any], dict[str, Any]]] = {}
        if swept:
            work = Path(tmp) / "decks"
            work.mkdir()
            deck = sweep_deck(tmp, d, board.circuit, [items[j][1] for j in swept], plan.nodeset,
                              analyses)
            plots = Runner(work, jobs=1).run_all([deck])["mc_batch"]
            for n, j in enumerate(swept):
                ops = plots["op"][n * n_ac:(n + 1) * n_ac]
                solved[j] = _one_point(ops), merged_ac(plots["ac"][n * n_ac:(n + 1) * n_ac])
        for j in sorted(near):
            solved[j] = _continued(Path(tmp), plan, d, circuits[j], f"walk{j}")
        out: list[RunFigures] = []
        d_key = f"p{run_key(0)}_d"
        for j, ((index, _), ckt) in enumerate(zip(items, circuits)):
            op, ac = solved[j]
            # (run again alone from the nominal point, as before, none of the
            # 17 such runs of 1000 of seed 1 came right: 1.3 s each for nothing)
            if j not in near and op_false(d, ckt, float(np.real(op[d_key][0])) * UM):
                op, ac = _continued(Path(tmp), plan, d, ckt, f"walk{j}b")
            if op_false(d, ckt, float(np.real(op[d_key][0])) * UM):
                fc = realized_as_designed(d, ckt, board.alpha_requested)
                op, ac = _resolve(Path(tmp), d, ckt, fc["fc"]["realized"], f"resolve{j}",
                                  analyses)
            out.append(_run_figures(plan, board, index, ckt, op, ac))
    return out


def _one_point(ops: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The operating point of a run's sweeps (each ``.ac`` solves its own,
    from the last one's): the first, unless another differs from it, then
    one whose displacement is NaN (:func:`_op_false` finds it false and the
    run is solved again)."""
    first = ops[0]
    x = np.array([np.real(v[0]) for v in first.values()])
    for op in ops[1:]:
        y = np.array([np.real(op[k][0]) for k in first])
        if not np.all(np.abs(x - y) <= 1e-9 + 1e-6 * np.abs(y)):
            return {**first, f"p{run_key(0)}_d": np.array([math.nan])}
    return first


def _run_figures(plan: Plan, board: BuiltBoard, index: int, ckt: Circuit, op: dict[str, Any],
                 ac: dict[str, Any]) -> RunFigures:
    """One run's figures, notes and checks from its ngspice .op and .ac."""
    d, alpha_req = board.design, board.alpha_requested
    key = run_key(0)
    f = np.real(ac["frequency"])
    h_ol = ac["pol_d"] * UM
    realized, figs = as_built_figures(d, ckt, alpha_req)
    h_cl = ac[f"p{key}_d"] * UM          # REF is 1 V AC
    share: dict[str, float] = {}
    loop, fault = loop_figures(d, ckt, realized, f, h_cl, h_ol, share)
    figs.update(loop)
    figs["dc_displacement_m"] = float(np.real(op[f"p{key}_d"][0])) * UM
    outs = {ref: float(np.real(op[v][0])) for ref, v in amp_outputs(ckt, key).items()}
    room = {ref: d.board.supply_v - amplifier(ckt[ref].part_name).swing_v - abs(v)
            for ref, v in outs.items()}
    figs["op_headroom_v"] = min(r for ref, r in room.items() if not rests_at_rail(ckt[ref]))
    notes: dict[str, str] = {}
    false_op = op_false(d, ckt, figs["dc_displacement_m"])
    if false_op:
        notes = {k: false_op for k in (*LOOP_FIGURES, "dc_displacement_m", "op_headroom_v")}
        for k in notes:
            figs[k] = math.nan
    elif fault:
        # a DRIVE clamp amplifier off its rail holds DRIVE at its limit:
        # the untrimmed offset asks the stage beyond the clamp's threshold
        held = [f"DRIVE clamp {ref} ({ckt[ref].role}) engaged at the operating point "
                f"(output {outs[ref]:.3g} V, off its rail; d = "
                f"{figs['dc_displacement_m'] * 1e6:.3g} µm)"
                for ref in outs if rests_at_rail(ckt[ref]) and room[ref] > OP_HEADROOM_MIN_V]
        why = "; ".join(held + [fault])
        notes = {k: why for k in LOOP_FIGURES}
    checks = run_checks(board, ckt, realized, figs, notes, plan.mismatch_limit_pct,
                        share).checks
    return index, figs, notes, checks
