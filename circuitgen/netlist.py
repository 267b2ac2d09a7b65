"""SPICE emitters: the channel subcircuit, the two-channel board and the
model library, as text that plain ``ngspice -b`` reads."""

from .circuit import PORTS
from .parts import part
from .units import spice_value

__all__ = ["channel_text", "board_text", "models_text", "CHANNEL", "MODELS_FILE",
           "CHANNEL_FILE", "BOARD_FILE", "part_objects"]

CHANNEL = "circuitgen_channel"
MODELS_FILE = "models.lib"
CHANNEL_FILE = "channel.cir"
BOARD_FILE = "board.cir"


def _line(c):
    nodes = " ".join(c.nodes)
    if c.kind == "U":
        return f"X{c.ref} {nodes} {c.part}"
    extra = "" if c.noisy else " noisy=0"
    return f"{c.ref} {nodes} {spice_value(c.value)}{extra}"


def channel_text(syn):
    """The ``circuitgen_channel`` subcircuit, grouped by stage. It includes
    nothing: the file that instantiates it includes the model library."""
    ckt, r = syn.circuit, syn.realized
    out = [f"* {CHANNEL}: one channel of the circuitgen strain + force feedback board",
           f"* alpha = {r['alpha']['realized']:.5g} 1/s, fc = {r['fc']['realized']:.5g} Hz, "
           f"g_H = {r['g_h']['realized']:.5g}, g_L = {r['g_l']['realized']:.5g}, "
           f"bridge gain = {r['bridge_gain']['realized']:.5g}",
           f"* ports: {' '.join(PORTS)}; node 0 is ground",
           f"* needs the models of {MODELS_FILE}",
           f".subckt {CHANNEL} {' '.join(PORTS)}"]
    from .circuit import STAGES
    for key, title in STAGES:
        comps = ckt.stage(key)
        if comps:
            out.append(f"* --- {title}")
            out += [_line(c) for c in comps]
    out += [f".ends {CHANNEL}", ""]
    return "\n".join(out)


def part_objects(d):
    names = []
    for role in ("force_buffer", "bridge_amp", "opamp", "reference"):
        n = getattr(d.parts, role)
        if n not in names:
            names.append(n)
    roles = {getattr(d.parts, r): r for r in ("force_buffer", "bridge_amp", "opamp", "reference")}
    return [part(roles[n], n) for n in names]


def models_text(d):
    from .models import library
    return library(part_objects(d))


def board_text(syn):
    """Both channels with the ± supplies and the models; no stimulus."""
    v = syn.design.board.supply_v
    out = ["* circuitgen board: two channels of strain + force feedback control",
           f".include {MODELS_FILE}",
           f".include {CHANNEL_FILE}",
           f"VCC VCC 0 DC {spice_value(v)}",
           f"VEE VEE 0 DC {spice_value(-v)}"]
    for ch in (1, 2):
        nodes = " ".join(p if p in ("VCC", "VEE") else f"{p}_{ch}" for p in PORTS)
        out.append(f"X{ch} {nodes} {CHANNEL}")
    out += [".end", ""]
    return "\n".join(out)
