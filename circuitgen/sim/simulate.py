"""simulate(board): every testbench of a build folder run once, as Results.

The decks (:mod:`circuitgen.sim.verification_decks`) are built from the
circuit read back from the folder's own ``channel.cir``; each deck runs
once (:class:`~circuitgen.sim.runner.Runner`); with ``decks_dir`` every deck
is also kept as a file that plain ``ngspice -b`` runs alone.
"""

from __future__ import annotations

import tempfile
import textwrap
import time
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

import numpy as np

from circuitgen.io.readback import BuiltBoard
from circuitgen.io.vendor_models import spiceinit_text
from circuitgen.sim.benches import FORCE_OPEN_CASES, PROTECTION_CASES, UM
from circuitgen.sim.deck import Deck
from circuitgen.sim.results import Results, Spectrum, Trace
from circuitgen.sim.runner import Runner
from circuitgen.sim.trim import TRIM_DECK, Trim, trim_board, trimmed_decks
from circuitgen.sim.verification_decks import build_decks, estimate_vector, vector_name

__all__ = ["simulate", "start", "Pending", "device_ref"]

def _noise(plots: dict[str, list[dict[str, Any]]], index: int, unit: str, scale: float = 1.0,
           ref_of: Callable[[str], str] | None = None) -> Spectrum:
    """The index-th .noise of a deck: spectrum plot then totals plot."""
    sp, tot = plots["noise"][2 * index], plots["noise"][2 * index + 1]

    def part(k: str, keys: Any) -> bool:
        """Whether ``k`` is one part of a device's noise listed beside its total
        (a resistor's _thermal, _1overf; a diode's _rs, _id, _1overf; a
        transistor's _rb, _ic, …: a vendor model's junctions, issue 21)."""
        base = k.rsplit("_", 1)[0]
        return (k.endswith(("_thermal", "_1overf"))
                or (base in keys and base not in ("onoise", "onoise_total")))
    contrib: dict[str, float] = {}
    if ref_of is not None:
        for k, val in tot.items():
            if k.startswith("onoise_total_") and not part(k, tot):
                ref = ref_of(k[len("onoise_total_"):])
                contrib[ref] = contrib.get(ref, 0.0) + (float(np.real(val[0])) * scale) ** 2
        contrib = {k: float(np.sqrt(v)) for k, v in sorted(contrib.items(), key=lambda kv: -kv[1])}
    devices = {k[len("onoise_"):].upper(): np.real(v) * scale for k, v in sp.items()
               if k.startswith("onoise_") and "." not in k and k != "onoise_spectrum"}
    if ref_of is not None:          # the board's parts too, each reference's devices summed
        power: dict[str, Any] = {}
        for k, v in sp.items():
            if k.startswith("onoise_") and "." in k and not part(k, sp):
                ref = ref_of(k[len("onoise_"):])
                power[ref] = power.get(ref, 0.0) + (np.real(v) * scale) ** 2
        devices.update({ref: np.sqrt(p) for ref, p in power.items() if ref not in devices})
    return Spectrum(np.real(sp["frequency"]), np.real(sp["onoise_spectrum"]) * scale, unit,
                    float(np.real(tot["onoise_total"][0])) * scale, contrib, devices)


def device_ref(dev: str) -> str:
    """'r.x1.xu4.xa1.rnoise_en' -> 'U4'; 'r.x1.r2' -> 'R2'; 'rgauge1' -> 'RGAUGE1'."""
    p = dev.split(".")
    if len(p) >= 3 and p[1] == "x1":
        return "U" + p[2][2:] if p[2].startswith("xu") else p[2].upper()
    return p[-1].upper()


class Pending:
    """Decks running in the background (:func:`start`); ``result()`` waits
    for them and returns the Results."""

    def __init__(self, board: BuiltBoard, decks_dir: str | Path | None,
                 progress: Callable[[str], None] | None, jobs: int | None,
                 start_jobs: int | None = None, only: Collection[str] | None = None,
                 trim: bool | None = None) -> None:
        self.board = board
        self.t0 = time.perf_counter()
        say = progress or (lambda msg: None)
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if decks_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="circuitgen-decks-")
            decks_dir = self._tmp.name
        spiceinit = spiceinit_text(board.design.models)
        # the bridge-zero trim first (issue 21): by default with vendor models
        # only, the built-in ones carry no offsets (their null is mid-travel)
        self.trim: Trim | None = None
        decks_board = board
        if bool(board.design.models) if trim is None else trim:
            self.trim, decks_board = trim_board(board, decks_dir, spiceinit)
            say(f"simulate: bridge trim set to {self.trim.setting:.4f} of its travel (board: "
                f"{self.trim.own:.4f}; SG {1e3 * self.trim.readings.get(self.trim.own, np.nan):.4g}"
                f" mV before, {1e3 * self.trim.residual_v:.3g} mV after)"
                + (f": {self.trim.why}" if self.trim.why else ""))
        self.decks, self.info = build_decks(decks_board)
        self.decks = trimmed_decks(self.decks, board, decks_board, decks_dir)
        if only is not None:
            self.decks = [dk for dk in self.decks if dk.name in only or dk.group in only]
        # wrapped to a 120-column terminal, as verify's table (issue 18)
        say(textwrap.fill(
            f"simulate: {len(self.decks)} ngspice decks "
            f"({', '.join(dk.name for dk in self.decks)})", 120, subsequent_indent="      ",
            break_on_hyphens=False, break_long_words=False))
        self.runner = Runner(decks_dir, jobs, start_jobs, spiceinit=spiceinit,
                             foreign=bool(board.design.models))
        self._future = self.runner.start(self.decks)

    def widen(self) -> None:
        """Run the remaining decks ``jobs`` at a time (see Runner.widen)."""
        self.runner.widen()

    def result(self) -> Results:
        """Wait for every deck; the Results."""
        try:
            plots, failed = self._future.settled()
        finally:
            self.runner.close()
            if self._tmp is not None:
                self._tmp.cleanup()
        res = Results(digest=self.board.digest, decks=[dk.name for dk in self.decks],
                      failed=failed)
        if self.trim is not None:
            res.op.update(self.trim.figures())
            if self.trim.why.startswith("ngspice failed"):
                res.failed[TRIM_DECK] = self.trim.why
        pscale = self.board.design.plant.dc_gain_m_per_v
        for dk in self.decks:
            if dk.name in failed:
                continue
            _extract(dk, plots[dk.name], res, self.board, self.info, pscale)
        res.timing = {"simulate_s": time.perf_counter() - self.t0,
                      "ngspice_s": self.runner.seconds, "runs": self.runner.runs,
                      "jobs": self.runner.jobs}
        return res


def start(board: BuiltBoard, decks_dir: str | Path | None = None,
          progress: Callable[[str], None] | None = None, jobs: int | None = None,
          start_jobs: int | None = None, only: Collection[str] | None = None,
          trim: bool | None = None) -> Pending:
    """Start every deck of ``board`` (or those named in ``only``) in the
    background, ``start_jobs`` at a time until ``Pending.widen()`` (default:
    ``jobs`` from the start); returns a Pending. ``trim``: set the bridge-zero
    trim first (:mod:`circuitgen.sim.trim`; default: when the design has
    ``[models]``)."""
    return Pending(board, decks_dir, progress, jobs, start_jobs, only, trim)


def simulate(board: BuiltBoard, decks_dir: str | Path | None = None,
             progress: Callable[[str], None] | None = None, jobs: int | None = None,
             only: Collection[str] | None = None, trim: bool | None = None) -> Results:
    """Run every deck of ``board`` (a :class:`~circuitgen.io.readback.BuiltBoard`)
    once, or only the decks named in ``only`` (a group's own bench); return
    the Results. ``decks_dir``: keep the decks (and the raw files they
    write) there; otherwise they run in a temporary folder. ``trim``: as
    :func:`start`."""
    return start(board, decks_dir, progress, jobs, only=only, trim=trim).result()


def _extract(deck: Deck, p: dict[str, list[dict[str, Any]]], res: Results, board: BuiltBoard,
             info: dict[str, Any], pscale: float) -> None:
    """The figures of one deck's plots into ``res``, by its bench (a case's
    deck of a bench of several, Deck.group: its own trace, ``<deck name>``)."""
    name = deck.bench
    d = board.design
    vout = info["vout"]
    pos = estimate_vector(board.circuit)
    if name == "channel_ref":
        res.op.update({f"channel.{k}": float(np.real(v[0])) for k, v in p["op"][0].items()})
        v = p["ac"][0]
        f = np.real(v["frequency"])
        res.add_response("integrator", f, v["drive"] / (v["ref"] - v[pos]), "V/V")
    elif name == "channel_strain":
        v = p["ac"][0]
        f = np.real(v["frequency"])
        diff = v["sgp"] - v["sgn"]
        res.add_response("bridge", f, diff / UM, "V/m")
        res.add_response("bridge_amp", f, v["x1.sg"] / diff, "V/V")
        res.add_response("strain_path", f, v[pos] / UM, "V/m")
        res.add_response("strain_path_bridge", f, v[pos] / diff, "V/V")
        sg_per_m = np.abs(v["x1.sg"]) / UM
        sp = _noise(p, 0, "V/√Hz", ref_of=device_ref)
        res.spectra["strain_sg"] = sp
        res.spectra["strain"] = Spectrum(sp.f, sp.density / np.interp(np.log(sp.f), np.log(f),
                                                                      sg_per_m), "m/√Hz")
    elif name == "channel_force":
        v = p["ac"][0]
        f = np.real(v["frequency"])
        res.add_response("force_path", f, v[pos] / UM, "V/m")
        res.add_response("force_path_fsense", f, v[pos] / v["fsense"], "V/V")
        res.add_response("force_sensor", f, v["x1.vf"] / v["fsrc"], "V/V")
        sp = _noise(p, 0, "V/√Hz")
        res.spectra["force_vf"] = sp
        res.spectra["force"] = Spectrum(sp.f, sp.density / abs(d.force.sensitivity_v_per_m), "m/√Hz")
    elif name == "filter_corners":
        v = p["ac"][0]
        f = np.real(v["frequency"])
        for key, *_ in info["variants"]:
            ps, pf = (estimate_vector(board.circuit, f"{key}{p}", f"_{key}{p}") for p in "sf")
            res.add_response(f"corner_{key}_strain", f, v[ps] / UM, "V/m")
            res.add_response(f"corner_{key}_force", f, v[pf] / v[f"fsense_{key}f"],
                             "V/V")
    elif name == "loop_closed":
        v = p["ac"][0]
        f = np.real(v["frequency"])
        res.add_response("loop_closed", f, v["pd"] * UM / v["ref"], "m/V")
        res.add_response("loop_closed_force", f, v["pvf"] / v["ref"], "V/V")
        mon = board.circuit.find("mon.amp")
        if mon is not None:                 # POS (loaded) over the monitor's input
            res.add_response("pos_monitor", f,
                             v["pos"] / v[vector_name(mon.nodes[0], board.circuit.ports)], "V/V")
        res.spectra["position"] = _noise(p, 0, "m/√Hz", UM, device_ref)
        if "pd" in (p.get("op") or [{}])[0]:   # the closed loop's DC point: the position
            res.op["loop_closed.d_m"] = float(np.real(p["op"][0]["pd"][0])) * UM
    elif name == "loop_noise_pos":
        res.spectra["pos"] = _noise(p, 0, "m/√Hz", pscale)
    elif name == "loop_open":
        v = p["ac"][0]
        f = np.real(v["frequency"])
        res.add_response("loop_open", f, v["pd"] * UM / v["drive"], "m/V")
        res.add_response("loop_open_force", f, v["pvf"] / v["drive"], "V/V")
    elif name == "gauge_probe":
        v = p["ac"][0]
        res.add_response("gauge1_to_d", np.real(v["frequency"]), v["pd"] * UM, "m/V")
    elif name == "protection_step":         # the ±40 V sensor step: currents (A), nodes (V)
        v = p["tran"][0]
        sig: dict[str, Any] = {}
        units: dict[str, str] = {}
        for tag in (t for t in PROTECTION_CASES if f"fsense_{t}" in v):
            sig[f"i_{tag}"] = np.real(v[f"i(vif_{tag})"] if f"i(vif_{tag})" in v
                                      else v[f"vif_{tag}#branch"])
            sig[f"fsense_{tag}"] = np.real(v[f"fsense_{tag}"])
            units[f"i_{tag}"], units[f"fsense_{tag}"] = "A", "V"
            for key, node in info["protection"].items():
                vec = (f"{node.lower()}_{tag}" if node.upper() in board.circuit.ports
                       else f"xf{tag}.{node.lower()}")
                sig[f"{key}_{tag}"] = np.real(v[vec])
                units[f"{key}_{tag}"] = "V"
        res.traces[deck.name] = Trace(np.real(v["time"]), sig, units)
    elif name == "fault_open":              # the open-gauge detection: FAULT per case (V)
        res.op.update({f"fault.{k[2:-1] if k.startswith('v(') else k}": float(np.real(v[0]))
                       for k, v in p["op"][0].items() if "fault" in k})
    elif name == "fault_force":             # the force sensor's detection: FAULT (V) per case
        v = p["tran"][0]
        t = np.real(v["time"])
        got = [k for k in FORCE_OPEN_CASES if f"fault_f{k}" in v]
        res.traces[deck.name] = Trace(t, {k: np.real(v[f"fault_f{k}"]) for k in got},
                                      {k: "V" for k in got})
    elif name in info["nonlinear"]:         # Figs. 16, 17: d (m) and the input (V)
        v = p["tran"][0]
        u = v.get("ref", v.get("drive"))
        sig = {"d": np.real(v["pd"]) * UM}
        if u is not None:
            sig["u"] = np.real(u)
        res.traces[f"nonlinear_{name}"] = Trace(np.real(v["time"]), sig, {"d": "m", "u": "V"})
    else:                                   # transients
        v = p["tran"][0]
        sig = {"d": np.real(v["pd"]) * UM}
        units = {"d": "m"}
        if name == "step":
            sig["ref"] = np.real(v["ref"])
            units["ref"] = "V"
        if name in ("step", "triangle_full", "triangle_closed", "full_step", "recovery"):
            for ref, vec in vout.items():
                sig[ref] = np.real(v[vec])
                units[ref] = "V"
        if "drive" in v:
            sig["drive"] = np.real(v["drive"])
            units["drive"] = "V"
        if name in ("full_step", "recovery"):
            sig["ref"] = np.real(v["ref"])
            units["ref"] = "V"
        res.traces[name] = Trace(np.real(v["time"]), sig, units)
