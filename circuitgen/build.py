"""The build step: design → synthesis → every output file, written atomically."""

import dataclasses
import json

from circuitgen import __version__
from circuitgen.io.bom import bom_csv, component_records
from circuitgen.analysis.noise_budget import _round, budget
from circuitgen.analysis.dc_budget import dc_budget
from circuitgen.model.design import SOURCES, validate
from circuitgen.io.spice import BENCH_FILE, BOARD_FILE, CHANNEL_FILE, DESIGN_FILE, MODELS_FILE, bench_text, board_text, channel_text, models_text, part_objects
from circuitgen.core.atomic import write_atomic
from circuitgen.emit.schematic.sheet import render_svgs
from circuitgen.synth.channel import synthesize

__all__ = ["DESIGN_FILE", "BOM_FILE", "DERIVED", "render", "build"]

BOM_FILE = "bom.csv"

#: What verify and report derive from a build folder's design (files, and
#: the folder ``report/``). A build removes them together with writing the
#: new design, so a folder never shows the results of another design.
DERIVED = ("verify.json", "results.npz", "report.html", "report")


def design_record(syn):
    d = syn.design
    inputs = d.to_dict()
    return {
        "circuitgen": __version__,
        "inputs": inputs,
        "alpha_source": syn.alpha_source,
        "sources": SOURCES,
        "derived": {
            "f_hp_hz": d.f_hp_hz,
            "g_h_requested": d.g_h,
            "g_l_requested": d.g_l,
            "pos_scale_m_per_v": d.plant.dc_gain_m_per_v,
        },
        "realized": syn.realized,
        "noise_budget": budget(syn),
        "dc_budget": _round(dc_budget(d, syn.circuit, syn.realized,
                                      syn.realized["alpha"]["requested"])),
        "parts": {p.name: {k: v for k, v in dataclasses.asdict(p).items()}
                  for p in part_objects(d)},
        "components": component_records(syn.circuit),
        "ports": list(syn.circuit.ports),
        "files": {"board": BOARD_FILE, "channel": CHANNEL_FILE, "models": MODELS_FILE,
                  "bench": BENCH_FILE, "bom": BOM_FILE},
    }


#: Schematic files already drawn in this process, by the text they draw
#: (channel.cir and design.json): drawing is 90 % of a build's time and is a
#: pure function of that text, so a second build of the same design (a test
#: suite, a rebuild with other outputs) reuses them. A few entries only.
_SVG_CACHE = {}
_SVG_CACHE_SIZE = 8


def _svgs(syn, key):
    if key not in _SVG_CACHE:
        if len(_SVG_CACHE) >= _SVG_CACHE_SIZE:
            _SVG_CACHE.pop(next(iter(_SVG_CACHE)))
        _SVG_CACHE[key] = render_svgs(syn)
    return dict(_SVG_CACHE[key])


def render(design):
    """Validate, synthesise and return (synthesis, {file name: text})."""
    syn = synthesize(validate(design))
    files = {
        BOARD_FILE: board_text(syn),
        CHANNEL_FILE: channel_text(syn),
        BENCH_FILE: bench_text(syn),
        MODELS_FILE: models_text(syn.design),
        DESIGN_FILE: json.dumps(design_record(syn), indent=2, ensure_ascii=False) + "\n",
        BOM_FILE: bom_csv(syn.circuit),
    }
    files.update(_svgs(syn, (files[CHANNEL_FILE], files[DESIGN_FILE])))
    return syn, files


def build(design, out_dir):
    """Render ``design`` and write it into ``out_dir``, removing the old
    design's DERIVED results in the same all-or-nothing step."""
    syn, files = render(design)
    write_atomic(out_dir, files, remove=DERIVED)
    return syn, files
