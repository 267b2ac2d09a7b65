"""The schematic's drawer: primitives (texts, wires, grounds, ports) and the
part symbols (passives, op-amps, in-amps, references, diode pairs, off-board
sensors), each placed on one schemdraw Drawing with its geometry kept.

Only schemdraw's SVG backend is used (no matplotlib).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import schemdraw
import schemdraw.elements as elm
from schemdraw.segments import Segment, SegmentPoly, SegmentText

from circuitgen.emit.schematic.records import (
    BLACK, FONT, FS_NET, FS_PART, FS_PIN, FS_RAIL, FS_TITLE, GROUND, OFF, PT_PER_UNIT, RAIL,
    TITLE, Body, Point, Terminal, Text, Wire, add, pt)
from circuitgen.model.circuit import Circuit, Component
from circuitgen.model.design import Design
from circuitgen.model.parts import PARTS, InAmp, OpAmp, Reference

__all__ = ["Drawer", "Pins"]

#: a symbol's pins: pin name -> point
Pins = dict[str, Point]


# ---------------------------------------------------------------- drawer

class Drawer:
    """Places symbols, wires and texts on one schemdraw Drawing and keeps
    the geometry of everything it placed."""

    def __init__(self, circuit: Circuit, design: Design | None = None) -> None:
        self.ckt = circuit
        self.design = design
        self.d = schemdraw.Drawing(canvas="svg", show=False)
        # fixed here, not taken from schemdraw's global style
        self.d.config(unit=3.0, inches_per_unit=PT_PER_UNIT / 72.0, fontsize=FS_PART,
                      font=FONT, color=BLACK, lw=2, ls="-", margin=0.1)
        self.terminals: list[Terminal] = []
        self.wires: list[Wire] = []
        self.texts: list[Text] = []
        self.grounds: list[Point] = []
        self.ports: list[tuple[str, Point]] = []
        self.bodies: list[Body] = []
        self.drawn: list[str] = []     # refs of circuit components placed
        #: (net, ref, index, dx, dy, halign, valign)
        self.hints: list[tuple[str, str, int, float, float, str, str]] = []
        self.offboard_items: list[Point] = []  # points of off-board geometry (for the box)
        self.full = True          # False: a one-stage sheet (no stage titles)
        self.outlines: list[tuple[Point, Point]] = []  # decoration lines (the off-board box)
        self._bbox: tuple[int, Any] = (0, None)  # (elements counted, their bounding box)

    def bbox(self) -> Any:
        """The drawing's bounding box, as ``Drawing.get_bbox`` gives it (the
        union of every element's), extended by the elements added since the
        last call instead of recomputed over all of them (placed elements
        do not move)."""
        from schemdraw.types import BBox
        n, bb = self._bbox
        els = self.d.elements
        for e in els[n:]:
            b = e.get_bbox(transform=True)
            bb = b if bb is None else BBox(min(bb.xmin, b.xmin), min(bb.ymin, b.ymin),
                                           max(bb.xmax, b.xmax), max(bb.ymax, b.ymax))
        self._bbox = (len(els), bb)
        return bb

    # -- primitives ------------------------------------------------------
    def shape(self, *segments: Any, zorder: int | None = None) -> Any:
        """Add segments as one element at the origin."""
        e = elm.Element()
        e.segments.extend(segments)
        if zorder is not None:
            e.zorder(zorder)
        self.d.add(e.at((0, 0)).theta(0))
        return e

    def text(self, s: str, xy: Point, halign: str = "left", valign: str = "center",
             fontsize: float = FS_NET, kind: str = "note", color: str = BLACK,
             net: str | None = None, ref: str | None = None, anchor: Point | None = None) -> Text:
        """Place a text and keep it."""
        xy = pt(*xy)
        # schemdraw parses the text as XML markup: escape the one character
        # it does not escape itself
        self.shape(SegmentText(xy, s.replace("&", "&amp;"),
                               align=(halign, valign),  # type: ignore[arg-type]
                               fontsize=fontsize, font=FONT, color=color, rotation=0))
        t = Text(s, kind, xy, halign, valign, fontsize, net, ref,
                 None if anchor is None else pt(*anchor))
        self.texts.append(t)
        return t

    def wire(self, net: str, *pts: Point, offboard: bool = False) -> None:
        """A wire of ``net`` through ``pts``."""
        points = [pt(*p) for p in pts]
        path = [points[0]]
        for a, b in zip(points, points[1:]):
            if a == b:
                continue
            self.wires.append(Wire(net, a, b, offboard))
            path.append(b)
            if offboard:
                self.offboard_items.extend([a, b])
        if len(path) > 1:
            self.shape(Segment(path, color=OFF if offboard else None))

    def ground(self, xy: Point, offboard: bool = False) -> None:
        """A ground symbol at ``xy``."""
        xy = pt(*xy)
        g = elm.Ground().at(xy).theta(0)
        if offboard:
            g.color(OFF)
            self.offboard_items.extend([xy, add(xy, 0, -0.7)])
        self.d.add(g)
        self.grounds.append(xy)

    def port(self, net: str, xy: Point, side: str) -> None:
        """A port circle of ``net`` at ``xy``, named on ``side``."""
        xy = pt(*xy)
        self.d.add(elm.Dot(open=True, radius=0.12).at(xy))
        off = 0.22
        pos = {"left": ((-off, 0), "right", "center"), "right": ((off, 0), "left", "center"),
               "up": ((0, off), "center", "bottom"), "down": ((0, -off), "center", "top"),
               "upright": ((0.2, 0.1), "left", "bottom")}
        (dx, dy), ha, va = pos[side]
        self.ports.append((net, xy))
        self.text(net, add(xy, dx, dy), ha, va, FS_NET + 1, "port", BLACK, net=net,
                  anchor=xy)

    def terminal(self, comp: Drawable, index: int, xy: Point, direction: Point,
                 offboard: bool = False) -> Point:
        """Keep ``comp``'s terminal ``index`` at ``xy``."""
        xy = pt(*xy)
        self.terminals.append(Terminal(comp.ref, index, comp.nodes[index], xy,
                                       direction, offboard))
        return xy

    def title(self, s: str, xy: Point) -> None:
        """A stage title (only on the whole-channel sheet)."""
        if self.full:
            self.text(s, xy, "left", "bottom", FS_TITLE, "title", TITLE)

    def hint(self, net: str, comp: Drawable, index: int, dx: float, dy: float, halign: str,
             valign: str) -> None:
        """Prefer to name ``net`` beside ``comp``'s terminal ``index``."""
        self.hints.append((net, comp.ref, index, dx, dy, halign, valign))

    # -- symbols ---------------------------------------------------------
    def passive(self, comp: Drawable, p0: Point, p1: Point, side: str, offboard: bool = False,
                label: Sequence[str] | None = None,
                note: str | None = None) -> tuple[Point, Point]:
        """A resistor or capacitor from ``p0`` (terminal 0) to ``p1``,
        labelled on ``side``; ``note`` is a small grey line under the label."""
        p0, p1 = pt(*p0), pt(*p1)
        cls = elm.Resistor if comp.kind == "R" else elm.Capacitor
        e = cls().endpoints(p0, p1)
        if offboard:
            e.color(OFF).linestyle("--")
        self.d.add(e)
        L = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        ux, uy = (p1[0] - p0[0]) / L, (p1[1] - p0[1]) / L
        self.terminal(comp, 0, p0, (-ux, -uy), offboard)
        self.terminal(comp, 1, p1, (ux, uy), offboard)
        c = ((p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2)
        half = 0.5 if comp.kind == "R" else 0.15
        w = 0.27
        poly = tuple(pt(c[0] + sx * half * ux - sy * w * uy, c[1] + sx * half * uy + sy * w * ux)
                     for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)))
        self.bodies.append(Body(comp.ref, poly))
        if offboard:
            self.offboard_items.extend(poly)
        else:
            self.drawn.append(comp.ref)
        lines = [comp.label] if label is None else list(label)
        sizes = [FS_NET if offboard else FS_PART] * len(lines)
        if note:
            lines.append(note)
            sizes.append(FS_RAIL)
        off = 0.4
        pos = {"above": ((0, off), "center", "bottom"), "below": ((0, -off), "center", "top"),
               "left": ((-off, 0), "right", "center"), "right": ((off, 0), "left", "center")}
        (dx, dy), ha, va = pos[side]
        h = FS_PART / PT_PER_UNIT * 1.15
        n = len(lines)
        for i, (s, fs) in enumerate(zip(lines, sizes)):
            if va == "center":
                y = c[1] + dy + h * ((n - 1) / 2 - i)
            elif va == "bottom":
                y = c[1] + dy + h * (n - 1 - i)
            else:
                y = c[1] + dy - h * i
            main = i == 0 and not offboard
            t = self.text(s, (c[0] + dx, y), ha, va, fs,
                          "offboard" if offboard else ("component" if main else "note"),
                          OFF if offboard else (BLACK if main else TITLE),
                          ref=comp.ref if main else None)
            if offboard:
                b = t.box
                self.offboard_items.extend([(b[0], b[1]), (b[2], b[3])])
        return p0, p1

    def _amp_common(self, comp: Component, pins: Pins, dirs: Mapping[str, tuple[float, float]],
                    poly: Iterable[Point]) -> Pins:
        info = PARTS[comp.part_name]
        pos = {}
        for i, name in enumerate(info.pins):
            pos[name] = self.terminal(comp, i, pins[name], dirs[name])
        for name in ("V+", "V-"):
            if name in pos:
                net = comp.nodes[info.pins.index(name)]
                p = pos[name]
                self.text(net, (p[0] - 0.1, p[1]), "right", "center", FS_RAIL, "rail",
                          RAIL, net=net, anchor=p)
        self.bodies.append(Body(comp.ref, tuple(pt(*q) for q in poly)))
        self.drawn.append(comp.ref)
        return pos

    def _signs(self, x: float, y_plus: float, y_minus: float, size: float = 0.12) -> list[Any]:
        return [Segment([pt(x - size, y_plus), pt(x + size, y_plus)]),
                Segment([pt(x, y_plus - size), pt(x, y_plus + size)]),
                Segment([pt(x - size, y_minus), pt(x + size, y_minus)])]

    def opamp(self, comp: Component, o: Point, top: str = "+") -> Pins:
        """An op-amp whose input terminals are at x = o.x, y = o.y ± 0.5
        (``top`` says which input is the upper one), output at (o.x+3, o.y),
        supply pins above and below."""
        P = lambda dx, dy: pt(o[0] + dx, o[1] + dy)  # noqa: E731
        tri = [P(0.5, 1.2), P(2.5, 0), P(0.5, -1.2)]
        yp, ym = (0.5, -0.5) if top == "+" else (-0.5, 0.5)
        self.shape(SegmentPoly(tri, closed=True),
                    Segment([P(0, 0.5), P(0.5, 0.5)]), Segment([P(0, -0.5), P(0.5, -0.5)]),
                    Segment([P(2.5, 0), P(3, 0)]),
                    Segment([P(1, 0.9), P(1, 1.5)]), Segment([P(1, -0.9), P(1, -1.5)]),
                    *self._signs(o[0] + 0.8, o[1] + yp, o[1] + ym))
        pins = {"+IN": P(0, yp), "-IN": P(0, ym), "OUT": P(3, 0), "V+": P(1, 1.5),
                "V-": P(1, -1.5)}
        dirs = {"+IN": (-1, 0), "-IN": (-1, 0), "OUT": (1, 0), "V+": (0, 1), "V-": (0, -1)}
        pos = self._amp_common(comp, pins, dirs, tri)
        self.text(comp.label, P(1.75, 0.55), "left", "bottom", FS_PART, "component",
                  ref=comp.ref)
        return pos

    def inamp(self, comp: Component, o: Point) -> Pins:
        """An instrumentation amplifier: +IN at (o.x, o.y+2), −IN at
        (o.x, o.y−2), RG between them, OUT at (o.x+4.5, o.y)."""
        P = lambda dx, dy: pt(o[0] + dx, o[1] + dy)  # noqa: E731
        tri = [P(0.5, 2.6), P(4, 0), P(0.5, -2.6)]
        ref_edge = -2.6 * (1 - 2.0 / 3.5)
        self.shape(SegmentPoly(tri, closed=True),
                    Segment([P(0, 2), P(0.5, 2)]), Segment([P(0, -2), P(0.5, -2)]),
                    Segment([P(0, 0.75), P(0.5, 0.75)]), Segment([P(0, -0.75), P(0.5, -0.75)]),
                    Segment([P(4, 0), P(4.5, 0)]),
                    Segment([P(1.5, 2.6 * (1 - 1 / 3.5)), P(1.5, 2.8)]),
                    Segment([P(1.5, -2.6 * (1 - 1 / 3.5)), P(1.5, -2.8)]),
                    Segment([P(2.5, ref_edge), P(2.5, -1.9)]),
                    *self._signs(o[0] + 0.8, o[1] + 2, o[1] - 2))
        pins = {"+IN": P(0, 2), "-IN": P(0, -2), "RG1": P(0, 0.75), "RG2": P(0, -0.75),
                "REF": P(2.5, -1.9), "OUT": P(4.5, 0), "V+": P(1.5, 2.8), "V-": P(1.5, -2.8)}
        dirs = {"+IN": (-1, 0), "-IN": (-1, 0), "RG1": (-1, 0), "RG2": (-1, 0),
                "REF": (0, -1), "OUT": (1, 0), "V+": (0, 1), "V-": (0, -1)}
        pos = self._amp_common(comp, pins, dirs, tri)
        self.text("RG", P(0.62, 0), "left", "center", FS_PIN, "pin", TITLE)
        self.text("REF", P(2.5, -0.75), "center", "center", FS_PIN, "pin", TITLE)
        self.text(comp.label, P(2.65, 1.3), "left", "bottom", FS_PART, "component",
                  ref=comp.ref)
        return pos

    def reference(self, comp: Component, o: Point) -> Pins:
        """A voltage reference box: VIN at o, OUT at (o.x+3.5, o.y), GND below."""
        P = lambda dx, dy: pt(o[0] + dx, o[1] + dy)  # noqa: E731
        box = [P(0.5, 0.8), P(3, 0.8), P(3, -0.8), P(0.5, -0.8)]
        has_nr = "TRIM/NR" in PARTS[comp.part_name].pins
        gx = 1.2 if has_nr else 1.75
        self.shape(SegmentPoly(box, closed=True),
                    Segment([P(0, 0), P(0.5, 0)]), Segment([P(3, 0), P(3.5, 0)]),
                    Segment([P(gx, -0.8), P(gx, -1.4)]),
                    *([Segment([P(2.5, -0.8), P(2.5, -1.4)])] if has_nr else []))
        pins = {"VIN": P(0, 0), "OUT": P(3.5, 0), "GND": P(gx, -1.4), "TRIM/NR": P(2.5, -1.4)}
        dirs = {"VIN": (-1, 0), "OUT": (1, 0), "GND": (0, -1), "TRIM/NR": (0, -1)}
        pos = self._amp_common(comp, pins, dirs, box)
        labels = [("VIN", P(0.6, 0.1), "left"), ("OUT", P(2.9, 0.1), "right"),
                  ("GND", P(gx, -0.45), "center")]
        if has_nr:
            labels.append(("NR", P(2.5, -0.45), "center"))
        for name, xy, ha in labels:
            self.text(name, xy, ha, "center", FS_PIN, "pin", TITLE)
        net = comp.nodes[PARTS[comp.part_name].pins.index("VIN")]
        self.text(net, P(-0.12, 0.08), "right", "bottom", FS_RAIL, "rail", RAIL, net=net,
                  anchor=pos["VIN"])
        self.text(comp.label, P(1.75, 0.95), "center", "bottom", FS_PART, "component",
                  ref=comp.ref)
        return pos

    def diode_pair(self, comp: Component, o: Point, reach: float = 1.6,
                   flip: bool = False) -> Pins:
        """A series diode pair, CA at ``o``: D2 from CA up to K, D1 from A
        (below) up to CA (``flip``: K below, A above); the rails' names
        beside K and A, or a ground symbol at the lower pin on ground."""
        P = lambda dx, dy: pt(o[0] + dx, o[1] + dy)  # noqa: E731
        info = PARTS[comp.part_name]
        up = -1 if flip else 1
        pins = {"CA": P(0, 0), "K": P(0, up * reach), "A": P(0, -up * reach)}
        dirs = {"CA": (0, 0), "K": (0, up), "A": (0, -up)}
        self.d.add(elm.Diode().endpoints(pins["CA"], pins["K"]))
        self.d.add(elm.Diode().endpoints(pins["A"], pins["CA"]))
        for i, name in enumerate(info.pins):
            self.terminal(comp, i, pins[name], dirs[name])
        for name in ("K", "A"):
            net = comp.nodes[info.pins.index(name)]
            p = pins[name]
            below = p[1] < o[1]
            if net == GROUND and below:
                self.ground(p)
                continue
            self.text(net, (p[0] + 0.15, p[1] + (-0.12 if below else 0.12)), "left",
                      "top" if below else "bottom", FS_RAIL, "rail", RAIL, net=net, anchor=p)
        w, m = 0.3, reach / 2
        for sgn in (1, -1):             # each diode's body, clear of the CA node
            y0, y1 = sorted((sgn * (m - 0.3), sgn * (m + 0.3)))
            self.bodies.append(Body(comp.ref, (P(-w, y0), P(w, y0), P(w, y1), P(-w, y1))))
        self.drawn.append(comp.ref)
        self.text(comp.label, P(-0.35, reach - 0.45), "right", "center", FS_PART, "component",
                  ref=comp.ref)
        return pins

    def part(self, comp: Component, o: Point, **kw: str) -> Pins:
        """An active part's symbol (op-amp, in-amp or reference) at ``o``."""
        info = PARTS[comp.part_name]
        if isinstance(info, OpAmp):
            return self.opamp(comp, o, **kw)
        if isinstance(info, InAmp):
            return self.inamp(comp, o)
        if isinstance(info, Reference):
            return self.reference(comp, o)
        raise TypeError(comp.part)  # pragma: no cover

    def offboard(self, name: str, kind: str, nets: Sequence[str], p0: Point, p1: Point,
                 side: str, lines: Sequence[str]) -> tuple[Point, Point]:
        """An off-board sensor element (not a component of the circuit)."""
        comp = _Offboard(name, kind, tuple(nets))
        return self.passive(comp, p0, p1, side, offboard=True, label=lines)

    # -- helpers used by the stages --------------------------------------
    def role(self, role: str) -> Component | None:
        """The component of ``role``, None when the circuit has none."""
        return self.ckt.find(role)

    def net_of(self, comp: Component, pin: str) -> str:
        """The net on ``comp``'s pin ``pin`` (its part's pin name)."""
        return comp.nodes[PARTS[comp.part_name].pins.index(pin)]


@dataclass(frozen=True)
class _Offboard:
    """An off-board sensor drawn like a passive (not in the circuit)."""

    ref: str
    kind: str
    nodes: tuple[str, ...]
    label: str = ""


class Drawable(Protocol):
    """What a symbol needs of the part it draws: a Component or an off-board sensor."""

    @property
    def ref(self) -> str: ...

    @property
    def kind(self) -> str: ...

    @property
    def nodes(self) -> tuple[str, ...]: ...

    @property
    def label(self) -> str: ...

