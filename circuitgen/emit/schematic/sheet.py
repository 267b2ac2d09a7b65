"""The schematic drawer: one channel's Circuit drawn as SVG with schemdraw.

The drawing is made from the same :class:`~circuitgen.circuit.Circuit` the
netlist and the BOM are written from; nothing about the board is described a
second time. Each stage has a layout function that places the stage's
components by their *role* (``force.amp``, ``gain_l.rf``, ...) and takes
every net name from the components' ``nodes``. Wires are drawn only between
terminals the layout joins; every net is then named at one of its terminals,
ports get an open circle with their netlist name, and the result is checked
geometrically against :meth:`Circuit.nets` before the SVG is returned.

Reading the drawing: the signal runs left to right. The strain path (bridge,
bridge amplifier, g_L) is the upper row, the force path (buffer, g_H) the
lower row; both meet in the complementary filter, then the summing stage,
the integrator and the DRIVE port. The sensors are off board: they are drawn
grey and dashed inside a dashed box, and join the board at the ports
(SGEXC, SGP, SGN, FSENSE). The supply decoupling is drawn at the bottom.

Only schemdraw's SVG backend is used (no matplotlib); the output is
deterministic, so the same circuit gives a byte-identical SVG.

Coordinates are schemdraw drawing units, y upwards; in the SVG a point
(x, y) is at (x·PT_PER_UNIT, −y·PT_PER_UNIT).
"""

import math
from dataclasses import dataclass

import schemdraw
import schemdraw.elements as elm
from schemdraw.segments import Segment, SegmentPoly, SegmentText

from circuitgen.model.circuit import PORTS, STAGES
from circuitgen.model.parts import PARTS, InAmp, OpAmp, Reference
from circuitgen.core.units import eng

__all__ = ["PT_PER_UNIT", "CHAR_EM", "GROUND", "Terminal", "Wire", "Text", "Body",
           "Sheet", "draw", "render_svgs", "text_box"]

#: SVG points per drawing unit (schemdraw's default 0.5 inch per unit).
PT_PER_UNIT = 36.0
#: Width of one character, in em, used to estimate text extents.
CHAR_EM = 0.6
#: The ground net.
GROUND = "0"

_FS_PART, _FS_NET, _FS_RAIL, _FS_PIN, _FS_TITLE, _FS_NOTE = 11, 10, 9, 7.5, 13, 10
_BLACK, _OFF, _NET, _RAIL, _TITLE = "black", "#808080", "#1a4f9c", "#9c1a1a", "#404040"
_TITLES = dict(STAGES)
#: CSS font list: a generic family last, so every browser picks a sans font
_FONT = "DejaVu Sans, Arial, Helvetica, sans-serif"


# ---------------------------------------------------------------- records

@dataclass(frozen=True)
class Terminal:
    """A drawn terminal: component ``ref``'s terminal ``index`` (netlist
    order) on ``net`` at ``xy``; ``direction`` points away from the part.
    ``offboard`` marks the sensors, which are not components of the circuit."""

    ref: str
    index: int
    net: str
    xy: tuple
    direction: tuple
    offboard: bool = False


@dataclass(frozen=True)
class Wire:
    """A straight wire from ``a`` to ``b``, drawn for ``net``."""

    net: str
    a: tuple
    b: tuple
    offboard: bool = False


@dataclass(frozen=True)
class Text:
    """A drawn text. ``xy`` with ``halign``/``valign`` is where schemdraw
    puts it; ``anchor`` is the point it names (a terminal for net and rail
    labels, the circle of a port). ``kind`` is one of component, net, rail,
    port, pin, offboard, title, note."""

    text: str
    kind: str
    xy: tuple
    halign: str
    valign: str
    fontsize: float
    net: str = None
    ref: str = None
    anchor: tuple = None

    @property
    def box(self):
        """(xmin, ymin, xmax, ymax) estimated from the font size."""
        return text_box(self.xy, self.text, self.fontsize, self.halign, self.valign)


@dataclass(frozen=True)
class Body:
    """Outline of a part symbol, a polygon (drawing units), for overlap checks."""

    ref: str
    polygon: tuple


@dataclass
class Sheet:
    """One drawn sheet: its SVG and the geometry it was drawn from.

    ``connections`` lists (net, xy) for every terminal of a circuit
    component on the sheet; ``grounds`` are the anchors of ground symbols,
    ``ports`` (net, xy) the port circles, ``dots`` the junction dots,
    ``bodies`` the part outlines and ``outlines`` the segments of the
    off-board box.
    """

    name: str
    svg: str
    components: tuple
    terminals: tuple
    wires: tuple
    texts: tuple
    grounds: tuple
    ports: tuple
    dots: tuple
    bodies: tuple
    outlines: tuple = ()

    @property
    def connections(self):
        return [(t.net, t.xy) for t in self.terminals if not t.offboard]

    @property
    def labels(self):
        """The texts that name a net: net labels, rails and ports."""
        return [t for t in self.texts if t.kind in ("net", "rail", "port")]


def text_box(xy, s, fontsize, halign, valign):
    """Estimated extent of a text.

    Parameters
    ----------
    xy : tuple of float
        Where the text is placed (drawing units).
    s : str
        The text.
    fontsize : float
        In points.
    halign, valign : str
        ``left``/``center``/``right`` and ``bottom``/``center``/``top``.

    Returns
    -------
    tuple of float
        (xmin, ymin, xmax, ymax) in drawing units, each character taken
        :data:`CHAR_EM` wide.
    """
    w = len(s) * CHAR_EM * fontsize / PT_PER_UNIT
    h = fontsize / PT_PER_UNIT
    x0 = xy[0] - {"left": 0.0, "center": w / 2, "right": w}[halign]
    y0 = xy[1] - {"bottom": 0.0, "center": h / 2, "top": h}[valign]
    return (x0, y0, x0 + w, y0 + h)


def _pt(x, y):
    return (round(x, 6) + 0.0, round(y, 6) + 0.0)


def _add(p, dx, dy):
    return _pt(p[0] + dx, p[1] + dy)


def _on_segment(p, a, b, eps=1e-6):
    (px, py), (ax, ay), (bx, by) = p, a, b
    cross = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
    if abs(cross) > eps * max(1.0, math.hypot(bx - ax, by - ay)):
        return False
    return (min(ax, bx) - eps <= px <= max(ax, bx) + eps
            and min(ay, by) - eps <= py <= max(ay, by) + eps)


class _Clusters:
    """Geometric connectivity: points joined by wires (also at T-junctions)."""

    def __init__(self, points, wires):
        self.parent = {}
        for p in points:
            self.parent.setdefault(p, p)
        for w in wires:
            self.parent.setdefault(w.a, w.a)
            self.parent.setdefault(w.b, w.b)
            self.union(w.a, w.b)
        pts = list(self.parent)
        for w in wires:
            for p in pts:
                if p not in (w.a, w.b) and _on_segment(p, w.a, w.b):
                    self.union(p, w.a)

    def find(self, p):
        self.parent.setdefault(p, p)
        while self.parent[p] != p:
            self.parent[p] = self.parent[self.parent[p]]
            p = self.parent[p]
        return p

    def union(self, a, b):
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


# ---------------------------------------------------------------- drawer

class _Drawer:
    """Places symbols, wires and texts on one schemdraw Drawing and keeps
    the geometry of everything it placed."""

    def __init__(self, circuit, design=None):
        self.ckt = circuit
        self.design = design
        self.d = schemdraw.Drawing(canvas="svg", show=False)
        # fixed here, not taken from schemdraw's global style
        self.d.config(unit=3.0, inches_per_unit=PT_PER_UNIT / 72.0, fontsize=_FS_PART,
                      font=_FONT, color=_BLACK, lw=2, ls="-", margin=0.1)
        self.terminals, self.wires, self.texts = [], [], []
        self.grounds, self.ports, self.bodies = [], [], []
        self.drawn = []          # refs of circuit components placed
        self.hints = []          # (net, ref, index, dx, dy, halign, valign)
        self.offboard_items = []  # points of off-board geometry (for the box)
        self.full = True          # False: a one-stage sheet (no stage titles)
        self.outlines = []        # decoration lines (the off-board box)
        self._bbox = (0, None)    # (elements counted, their bounding box)

    def bbox(self):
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
    def _shape(self, *segments, zorder=None):
        e = elm.Element()
        e.segments.extend(segments)
        if zorder is not None:
            e.zorder(zorder)
        self.d.add(e.at((0, 0)).theta(0))
        return e

    def text(self, s, xy, halign="left", valign="center", fontsize=_FS_NET,
             kind="note", color=_BLACK, net=None, ref=None, anchor=None):
        xy = _pt(*xy)
        # schemdraw parses the text as XML markup: escape the one character
        # it does not escape itself
        self._shape(SegmentText(xy, s.replace("&", "&amp;"), align=(halign, valign),
                                fontsize=fontsize, font=_FONT, color=color, rotation=0))
        t = Text(s, kind, xy, halign, valign, fontsize, net, ref,
                 None if anchor is None else _pt(*anchor))
        self.texts.append(t)
        return t

    def wire(self, net, *pts, offboard=False):
        pts = [_pt(*p) for p in pts]
        path = [pts[0]]
        for a, b in zip(pts, pts[1:]):
            if a == b:
                continue
            self.wires.append(Wire(net, a, b, offboard))
            path.append(b)
            if offboard:
                self.offboard_items.extend([a, b])
        if len(path) > 1:
            self._shape(Segment(path, color=_OFF if offboard else None))

    def ground(self, xy, offboard=False):
        xy = _pt(*xy)
        g = elm.Ground().at(xy).theta(0)
        if offboard:
            g.color(_OFF)
            self.offboard_items.extend([xy, _add(xy, 0, -0.7)])
        self.d.add(g)
        self.grounds.append(xy)

    def port(self, net, xy, side):
        xy = _pt(*xy)
        self.d.add(elm.Dot(open=True, radius=0.12).at(xy))
        off = 0.22
        pos = {"left": ((-off, 0), "right", "center"), "right": ((off, 0), "left", "center"),
               "up": ((0, off), "center", "bottom"), "down": ((0, -off), "center", "top"),
               "upright": ((0.2, 0.1), "left", "bottom")}
        (dx, dy), ha, va = pos[side]
        self.ports.append((net, xy))
        self.text(net, _add(xy, dx, dy), ha, va, _FS_NET + 1, "port", _BLACK, net=net,
                  anchor=xy)

    def terminal(self, comp, index, xy, direction, offboard=False):
        xy = _pt(*xy)
        self.terminals.append(Terminal(comp.ref, index, comp.nodes[index], xy,
                                       direction, offboard))
        return xy

    def title(self, s, xy):
        """A stage title (only on the whole-channel sheet)."""
        if self.full:
            self.text(s, xy, "left", "bottom", _FS_TITLE, "title", _TITLE)

    def hint(self, net, comp, index, dx, dy, halign, valign):
        """Prefer to name ``net`` beside ``comp``'s terminal ``index``."""
        self.hints.append((net, comp.ref, index, dx, dy, halign, valign))

    # -- symbols ---------------------------------------------------------
    def passive(self, comp, p0, p1, side, offboard=False, label=None, note=None):
        """A resistor or capacitor from ``p0`` (terminal 0) to ``p1``,
        labelled on ``side``; ``note`` is a small grey line under the label."""
        p0, p1 = _pt(*p0), _pt(*p1)
        cls = elm.Resistor if comp.kind == "R" else elm.Capacitor
        e = cls().endpoints(p0, p1)
        if offboard:
            e.color(_OFF).linestyle("--")
        self.d.add(e)
        L = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        ux, uy = (p1[0] - p0[0]) / L, (p1[1] - p0[1]) / L
        self.terminal(comp, 0, p0, (-ux, -uy), offboard)
        self.terminal(comp, 1, p1, (ux, uy), offboard)
        c = ((p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2)
        half = 0.5 if comp.kind == "R" else 0.15
        w = 0.27
        poly = tuple(_pt(c[0] + sx * half * ux - sy * w * uy, c[1] + sx * half * uy + sy * w * ux)
                     for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)))
        self.bodies.append(Body(comp.ref, poly))
        if offboard:
            self.offboard_items.extend(poly)
        else:
            self.drawn.append(comp.ref)
        lines = [comp.label] if label is None else list(label)
        sizes = [_FS_NET if offboard else _FS_PART] * len(lines)
        if note:
            lines.append(note)
            sizes.append(_FS_RAIL)
        off = 0.4
        pos = {"above": ((0, off), "center", "bottom"), "below": ((0, -off), "center", "top"),
               "left": ((-off, 0), "right", "center"), "right": ((off, 0), "left", "center")}
        (dx, dy), ha, va = pos[side]
        h = _FS_PART / PT_PER_UNIT * 1.15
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
                          _OFF if offboard else (_BLACK if main else _TITLE),
                          ref=comp.ref if main else None)
            if offboard:
                b = t.box
                self.offboard_items.extend([(b[0], b[1]), (b[2], b[3])])
        return p0, p1

    def _amp_common(self, comp, pins, dirs, poly):
        info = PARTS[comp.part]
        pos = {}
        for i, name in enumerate(info.pins):
            pos[name] = self.terminal(comp, i, pins[name], dirs[name])
        for name in ("V+", "V-"):
            if name in pos:
                net = comp.nodes[info.pins.index(name)]
                p = pos[name]
                self.text(net, (p[0] - 0.1, p[1]), "right", "center", _FS_RAIL, "rail",
                          _RAIL, net=net, anchor=p)
        self.bodies.append(Body(comp.ref, tuple(_pt(*q) for q in poly)))
        self.drawn.append(comp.ref)
        return pos

    def _signs(self, x, y_plus, y_minus, size=0.12):
        return [Segment([_pt(x - size, y_plus), _pt(x + size, y_plus)]),
                Segment([_pt(x, y_plus - size), _pt(x, y_plus + size)]),
                Segment([_pt(x - size, y_minus), _pt(x + size, y_minus)])]

    def opamp(self, comp, o, top="+"):
        """An op-amp whose input terminals are at x = o.x, y = o.y ± 0.5
        (``top`` says which input is the upper one), output at (o.x+3, o.y),
        supply pins above and below."""
        P = lambda dx, dy: _pt(o[0] + dx, o[1] + dy)  # noqa: E731
        tri = [P(0.5, 1.2), P(2.5, 0), P(0.5, -1.2)]
        yp, ym = (0.5, -0.5) if top == "+" else (-0.5, 0.5)
        self._shape(SegmentPoly(tri, closed=True),
                    Segment([P(0, 0.5), P(0.5, 0.5)]), Segment([P(0, -0.5), P(0.5, -0.5)]),
                    Segment([P(2.5, 0), P(3, 0)]),
                    Segment([P(1, 0.9), P(1, 1.5)]), Segment([P(1, -0.9), P(1, -1.5)]),
                    *self._signs(o[0] + 0.8, o[1] + yp, o[1] + ym))
        pins = {"+IN": P(0, yp), "-IN": P(0, ym), "OUT": P(3, 0), "V+": P(1, 1.5),
                "V-": P(1, -1.5)}
        dirs = {"+IN": (-1, 0), "-IN": (-1, 0), "OUT": (1, 0), "V+": (0, 1), "V-": (0, -1)}
        pos = self._amp_common(comp, pins, dirs, tri)
        self.text(comp.label, P(1.75, 0.55), "left", "bottom", _FS_PART, "component",
                  ref=comp.ref)
        return pos

    def inamp(self, comp, o):
        """An instrumentation amplifier: +IN at (o.x, o.y+2), −IN at
        (o.x, o.y−2), RG between them, OUT at (o.x+4.5, o.y)."""
        P = lambda dx, dy: _pt(o[0] + dx, o[1] + dy)  # noqa: E731
        tri = [P(0.5, 2.6), P(4, 0), P(0.5, -2.6)]
        ref_edge = -2.6 * (1 - 2.0 / 3.5)
        self._shape(SegmentPoly(tri, closed=True),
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
        self.text("RG", P(0.62, 0), "left", "center", _FS_PIN, "pin", _TITLE)
        self.text("REF", P(2.5, -0.75), "center", "center", _FS_PIN, "pin", _TITLE)
        self.text(comp.label, P(2.65, 1.3), "left", "bottom", _FS_PART, "component",
                  ref=comp.ref)
        return pos

    def reference(self, comp, o):
        """A voltage reference box: VIN at o, OUT at (o.x+3.5, o.y), GND below."""
        P = lambda dx, dy: _pt(o[0] + dx, o[1] + dy)  # noqa: E731
        box = [P(0.5, 0.8), P(3, 0.8), P(3, -0.8), P(0.5, -0.8)]
        has_nr = "TRIM/NR" in PARTS[comp.part].pins
        gx = 1.2 if has_nr else 1.75
        self._shape(SegmentPoly(box, closed=True),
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
            self.text(name, xy, ha, "center", _FS_PIN, "pin", _TITLE)
        net = comp.nodes[PARTS[comp.part].pins.index("VIN")]
        self.text(net, P(-0.12, 0.08), "right", "bottom", _FS_RAIL, "rail", _RAIL, net=net,
                  anchor=pos["VIN"])
        self.text(comp.label, P(1.75, 0.95), "center", "bottom", _FS_PART, "component",
                  ref=comp.ref)
        return pos

    def diode_pair(self, comp, o, reach=1.6, flip=False):
        """A series diode pair, CA at ``o``: D2 from CA up to K, D1 from A
        (below) up to CA (``flip``: K below, A above); the rails' names
        beside K and A, or a ground symbol at the lower pin on ground."""
        P = lambda dx, dy: _pt(o[0] + dx, o[1] + dy)  # noqa: E731
        info = PARTS[comp.part]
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
                      "top" if below else "bottom", _FS_RAIL, "rail", _RAIL, net=net, anchor=p)
        w, m = 0.3, reach / 2
        for sgn in (1, -1):             # each diode's body, clear of the CA node
            y0, y1 = sorted((sgn * (m - 0.3), sgn * (m + 0.3)))
            self.bodies.append(Body(comp.ref, (P(-w, y0), P(w, y0), P(w, y1), P(-w, y1))))
        self.drawn.append(comp.ref)
        self.text(comp.label, P(-0.35, reach - 0.45), "right", "center", _FS_PART, "component",
                  ref=comp.ref)
        return pins

    def part(self, comp, o, **kw):
        info = PARTS[comp.part]
        if isinstance(info, OpAmp):
            return self.opamp(comp, o, **kw)
        if isinstance(info, InAmp):
            return self.inamp(comp, o)
        if isinstance(info, Reference):
            return self.reference(comp, o)
        raise TypeError(comp.part)  # pragma: no cover

    def offboard(self, name, kind, nets, p0, p1, side, lines):
        """An off-board sensor element (not a component of the circuit)."""
        comp = _Offboard(name, kind, tuple(nets))
        return self.passive(comp, p0, p1, side, offboard=True, label=lines)

    # -- helpers used by the stages --------------------------------------
    def role(self, role):
        found = [c for c in self.ckt.components if c.role == role]
        return found[0] if len(found) == 1 else None

    def net_of(self, comp, pin):
        return comp.nodes[PARTS[comp.part].pins.index(pin)]


@dataclass(frozen=True)
class _Offboard:
    ref: str
    kind: str
    nodes: tuple


# ---------------------------------------------------------------- stages
#
# Each stage function draws one stage at origin ``o`` and returns
# (inputs, outputs): net -> point where a wire from another stage attaches.

def _follower_loop(dr, net, pos, below=True, reach=2.5):
    """Feedback wire from OUT to -IN around the op-amp (below or above)."""
    out, neg = pos["OUT"], pos["-IN"]
    node = _add(out, 0.5, 0)
    y = out[1] - reach if below else out[1] + reach
    dr.wire(net, out, node, (node[0], y), (neg[0] - 0.5, y), (neg[0] - 0.5, neg[1]), neg)
    return node


def _stage_force_buffer(dr, o):
    rb, amp = dr.role("force.rbias"), dr.role("force.amp")
    if rb is None or amp is None:
        return {}, {}
    rl, cl, rp = dr.role("force.rlimit"), dr.role("force.clamp"), dr.role("force.rpin")
    fs = rb.nodes[0]
    vf = dr.net_of(amp, "OUT")
    x, y = o
    if fs in PORTS:
        dr.port(fs, (x, y), "upright")
        sx = x - 3.4
        dr.wire(fs, (x, y), (sx, y), offboard=True)
        cs = dr.design.force.capacitance_f if dr.design is not None else None
        lines = ["force sensor"] + ([eng(cs, "F")] if cs else []) + ["off board"]
        dr.offboard("force sensor", "C", (fs, GROUND), (sx, y), (sx, y - 2), "right", lines)
        dr.ground((sx, y - 2), offboard=True)
    node = (x + 1.5, y)
    dr.passive(rb, node, (x + 1.5, y - 2), "right")
    if rb.nodes[1] == GROUND:
        dr.ground((x + 1.5, y - 2))
    xa = x + 4
    if None not in (rl, cl, rp) and rl.nodes[0] == fs and rp.nodes[1] == dr.net_of(amp, "+IN"):
        # input protection: R_limit, the clamp to the rails, R_pin
        dr.wire(fs, (x, y), node)
        cx = x + 5.5
        dr.passive(rl, (x + 2.5, y), (cx - 0.5, y), "above")
        dr.wire(fs, node, (x + 2.5, y))
        dr.diode_pair(cl, (cx, y))
        dr.wire(rl.nodes[1], (cx - 0.5, y), (cx, y), (cx + 0.5, y))
        dr.passive(rp, (cx + 0.5, y), (cx + 3.0, y), "below")
        xa = cx + 3.5
        pos = dr.part(amp, (xa, y - 0.5), top="+")
        dr.wire(rp.nodes[1], (cx + 3.0, y), pos["+IN"])
        dr.hint(rl.nodes[1], rl, 1, 0.12, -0.12, "left", "top")
        dr.text("guard ring around FSENSE, fclamp, fin: driven by VF", (x + 0.2, y - 3.6),
                "left", "top", _FS_NOTE - 1, "note", _TITLE)
    else:
        pos = dr.part(amp, (xa, y - 0.5), top="+")
        dr.wire(fs, (x, y), node, pos["+IN"])
    out = _follower_loop(dr, vf, pos, below=True)
    dr.hint(vf, amp, 2, 0.12, 0.12, "left", "bottom")
    dr.title(_TITLES["force_buffer"], (x + 1.0, y + 2.1))
    return {}, {vf: out}


def _stage_bridge(dr, o):
    ref, cref, exc = dr.role("exc.ref"), dr.role("exc.cref"), dr.role("exc.amp")
    d1, d2 = dr.role("bridge.dummy1"), dr.role("bridge.dummy2")
    if None in (ref, cref, exc, d1, d2):
        return {}, {}
    x, y = o
    sgexc, sgp = d1.nodes
    sgn = d2.nodes[0]
    vref = dr.net_of(ref, "OUT")
    # ports and on-board bridge completion
    pe, pp, pn = (x, y + 5), (x, y + 2), (x, y - 2)
    for net, p in ((sgexc, pe), (sgp, pp), (sgn, pn)):
        dr.port(net, p, "upright")
    cx = x + 4.5
    dr.passive(d1, (cx, y + 5), (cx, y + 2), "left", note="dummy gauge")
    dr.passive(d2, (cx, y - 2), (cx, y - 4), "left", note="dummy gauge")
    if d2.nodes[1] == GROUND:
        dr.ground((cx, y - 4))
    dr.wire(sgexc, pe, (cx, y + 5))
    dr.wire(sgp, pp, (cx, y + 2))
    dr.wire(sgn, pn, (cx, y - 2))
    # 5 V excitation: reference, its capacitor and the buffer
    ye = y + 9
    rpos = dr.part(ref, (x - 5, ye))
    dr.ground(rpos["GND"])
    cnr = dr.role("exc.cnr")
    if cnr is not None and "TRIM/NR" in rpos:
        nr_net = dr.net_of(ref, "TRIM/NR")
        top = rpos["TRIM/NR"]
        dr.passive(cnr, top, (top[0], top[1] - 2), "right")
        if cnr.nodes[1] == GROUND:
            dr.ground((top[0], top[1] - 2))
        dr.hint(nr_net, ref, 3, 0.12, -0.3, "left", "top")
    cnode = (x - 0.5, ye)
    dr.passive(cref, cnode, (x - 0.5, ye - 2), "left")
    dr.ground((x - 0.5, ye - 2))
    epos = dr.part(exc, (x + 1, ye - 0.5), top="+")
    dr.wire(vref, rpos["OUT"], cnode, epos["+IN"])
    dr.hint(vref, ref, 1, 0.12, 0.12, "left", "bottom")
    out, neg = epos["OUT"], epos["-IN"]
    corner = (cx, ye - 2.5)
    dr.wire(sgexc, out, (cx, out[1]), corner, (cx, y + 5))
    dr.wire(sgexc, corner, (neg[0] - 0.5, corner[1]), (neg[0] - 0.5, neg[1]), neg)
    # bridge-zero trim: the trimmer (its two halves) from SGEXC to ground,
    # R_bal from the wiper; R_bal's far end is named SGP
    up, lo, rbal = dr.role("trim.upper"), dr.role("trim.lower"), dr.role("trim.rbal")
    if None not in (up, lo, rbal):
        tx, top = cx + 2.5, out[1]
        wiper = (tx, top - 1.5)
        dr.wire(sgexc, (cx, top), (tx, top))
        dr.passive(up, (tx, top), wiper, "left", note="trimmer")
        dr.passive(lo, wiper, (tx, top - 3.0), "left")
        if lo.nodes[1] == GROUND:
            dr.ground((tx, top - 3.0))
        dr.passive(rbal, wiper, (tx + 2.5, wiper[1]), "above", note="balance")
        dr.hint(rbal.nodes[0], rbal, 0, -0.3, -0.1, "right", "top")
    # off-board gauges
    g = dr.design.strain.gauge_ohm if dr.design is not None else None
    val = [eng(g, "Ω")] if g else []
    gx2, gx1 = x - 4, x - 1.7
    dr.wire(sgexc, pe, (gx2, pe[1]), offboard=True)
    dr.wire(sgn, pn, (gx2, pn[1]), offboard=True)
    dr.offboard("gauge 2", "R", (sgexc, sgn), (gx2, pe[1]), (gx2, pn[1]), "left",
                ["gauge 2"] + val)
    dr.wire(sgp, pp, (gx1, pp[1]), offboard=True)
    dr.offboard("gauge 1", "R", (sgp, GROUND), (gx1, pp[1]), (gx1, y + 0.2), "left",
                ["gauge 1"] + val)
    dr.ground((gx1, y + 0.2), offboard=True)
    dr.title(_TITLES["bridge"], (x - 5.6, ye + 1.75))
    return {}, {sgp: (cx, y + 2), sgn: (cx, y - 2)}


def _one_inamp(dr, ina, rg, o):
    """An in-amp at ``o`` with its RG to the left and REF's ground."""
    x, y = o
    pos = dr.part(ina, o)
    if dr.net_of(ina, "REF") == GROUND:
        dr.ground(pos["REF"])
    if rg is not None:
        a, b = (x - 0.8, y + 0.75), (x - 0.8, y - 0.75)
        dr.passive(rg, a, b, "left")
        dr.wire(rg.nodes[0], pos["RG1"], a)
        dr.wire(rg.nodes[1], b, pos["RG2"])
        dr.hint(rg.nodes[0], ina, 2, -0.1, 0.12, "right", "bottom")
        dr.hint(rg.nodes[1], ina, 3, -0.1, -0.12, "right", "top")
    dr.hint(dr.net_of(ina, "OUT"), ina, 5, 0.12, 0.12, "left", "bottom")
    return pos


#: the second in-amp sits this far below the first
_INA_B_DY = 7.0


def _stage_bridge_amp(dr, o):
    ina, rg = dr.role("ina.amp"), dr.role("ina.rg")
    if ina is None:
        return {}, {}
    x, y = o
    pos = _one_inamp(dr, ina, rg, o)
    dr.title(_TITLES["bridge_amp"], (x - 0.9, y + 3.35))
    ins = {dr.net_of(ina, "+IN"): pos["+IN"], dr.net_of(ina, "-IN"): pos["-IN"]}
    sg = dr.net_of(ina, "OUT")
    # the second in-amp below, its inputs named SGP/SGN (wires to them would
    # cross), and the averaging resistors from both outputs into SG
    ina_b, ra, rb = dr.role("ina.amp_b"), dr.role("ina.ravg_a"), dr.role("ina.ravg_b")
    if None in (ina_b, ra, rb) or ra.nodes[0] != sg or rb.nodes[0] != dr.net_of(ina_b, "OUT"):
        return ins, {sg: _add(pos["OUT"], 0, 0)}
    yb = y - _INA_B_DY
    pos_b = _one_inamp(dr, ina_b, dr.role("ina.rg_b"), (x, yb))
    for pin, dy, va in (("+IN", 0.12, "bottom"), ("-IN", -0.12, "top")):
        dr.hint(dr.net_of(ina_b, pin), ina_b, PARTS[ina_b.part].pins.index(pin), -0.1, dy,
                "right", va)
    xs = pos["OUT"][0] + 3.0
    dr.passive(ra, pos["OUT"], (xs, y), "above", note="averaging")
    dr.passive(rb, pos_b["OUT"], (xs, yb), "above", note="averaging")
    dr.wire(rb.nodes[1], (xs, yb), (xs, y), (xs + 1.5, y))
    return ins, {ra.nodes[1]: (xs + 1.5, y)}


def _inverting(dr, rin, fb, amp, o, hint_dx):
    """An inverting stage drawn left to right: ``rin`` into the −input at
    ``o``, the feedback element ``fb`` above from the −input to the output.
    Returns (the amplifier's pin positions, the output corner)."""
    x, y = o
    n = rin.nodes[1]
    dst = fb.nodes[1]
    dr.passive(rin, (x, y), (x + 3, y), "above")
    pos = dr.part(amp, (x + 3.5, y - 0.5), top="-")
    dr.wire(n, (x + 3, y), pos["-IN"])
    if dr.net_of(amp, "+IN") == GROUND:
        dr.ground(pos["+IN"])
    out = _add(pos["OUT"], 0.5, 0)
    dr.passive(fb, (x + 3, y + 2), (out[0], y + 2), "above")
    dr.wire(n, (x + 3, y), (x + 3, y + 2))
    dr.wire(dst, pos["OUT"], out, (out[0], y + 2))
    dr.hint(n, fb, 0, hint_dx, 0.0, "right", "center")
    return pos, out


def _gain(dr, prefix, o, title=None):
    """A gain stage in any of the four topologies of synth._scaler: the
    input enters at ``o``; returns (inputs, outputs)."""
    amp = dr.role(f"{prefix}.amp")
    if amp is None:
        return {}, {}
    r = {k: dr.role(f"{prefix}.{k}") for k in ("rin", "rf", "rg", "ra", "rb")}
    x, y = o
    src = None
    if r["rin"] is not None and r["rf"] is not None:          # inverting
        rin, rf = r["rin"], r["rf"]
        src, n = rin.nodes
        dst = rf.nodes[1]
        pos, out = _inverting(dr, rin, rf, amp, (x, y), -0.12)
        inp = (x, y)
    elif r["rf"] is not None and r["rg"] is not None:         # non-inverting
        rf, rg = r["rf"], r["rg"]
        dst, n = rf.nodes
        pos = dr.part(amp, (x, y - 0.5), top="+")
        src = dr.net_of(amp, "+IN")
        out = _add(pos["OUT"], 0.5, 0)
        node = (x - 0.5, y - 3)
        dr.passive(rf, (out[0], y - 3), node, "below")
        dr.passive(rg, node, (x - 0.5, y - 5), "left")
        if rg.nodes[1] == GROUND:
            dr.ground((x - 0.5, y - 5))
        dr.wire(n, pos["-IN"], (x - 0.5, pos["-IN"][1]), node)
        dr.wire(dst, pos["OUT"], out, (out[0], y - 3))
        dr.hint(n, rg, 0, -0.12, 0.12, "right", "bottom")
        inp = pos["+IN"]
    elif r["ra"] is not None and r["rb"] is not None:         # divider + follower
        ra, rb = r["ra"], r["rb"]
        src, p = ra.nodes
        dr.passive(ra, (x, y), (x + 3, y), "above")
        dr.passive(rb, (x + 3, y), (x + 3, y - 2), "left")
        if rb.nodes[1] == GROUND:
            dr.ground((x + 3, y - 2))
        pos = dr.part(amp, (x + 5.5, y - 0.5), top="+")
        dr.wire(p, (x + 3, y), pos["+IN"])
        dst = dr.net_of(amp, "OUT")
        out = _follower_loop(dr, dst, pos, below=True)
        dr.hint(p, ra, 1, 0.12, 0.12, "left", "bottom")
        inp = (x, y)
    else:                                                     # follower
        pos = dr.part(amp, (x, y - 0.5), top="+")
        src = dr.net_of(amp, "+IN")
        dst = dr.net_of(amp, "OUT")
        out = _follower_loop(dr, dst, pos, below=True)
        inp = pos["+IN"]
    dr.hint(dst, amp, 2, 0.12, 0.12, "left", "bottom")
    if title:
        dr.text(title, (x - 0.5, y + 2.6), "left", "bottom", _FS_TITLE, "title", _TITLE)
    return {src: inp}, {dst: out}


def _stage_filter(dr, x0, ya, yb):
    r, c = dr.role("filter.r"), dr.role("filter.c")
    if r is None or c is None:
        return {}, {}
    a, xn = r.nodes
    b = c.nodes[0]
    dr.passive(r, (x0, ya), (x0 + 3, ya), "above")
    dr.passive(c, (x0, yb), (x0 + 3, yb), "above")
    node = (x0 + 3.5, ya)
    dr.wire(xn, (x0 + 3, ya), node)
    dr.wire(c.nodes[1], (x0 + 3, yb), (x0 + 3.5, yb), node)
    dr.hint(xn, r, 1, 0.12, 0.12, "left", "bottom")
    dr.hint(a, r, 0, -0.12, 0.12, "right", "bottom")
    dr.hint(b, c, 0, -0.12, 0.12, "right", "bottom")
    dr.title("Complementary", (x0 - 0.3, ya + 2.1))
    dr.title("filter F_L, F_H", (x0 - 0.3, ya + 1.65))
    return {a: (x0, ya), b: (x0, yb)}, {xn: node}


def _stage_summing(dr, o):
    buf, diff = dr.role("pos.amp"), dr.role("err.amp")
    r1, r2, r3, r4 = (dr.role(f"err.r{i}") for i in range(1, 5))
    if None in (buf, diff, r1, r2, r3, r4):
        return {}, {}
    x, y = o
    xin = dr.net_of(buf, "+IN")
    pos_net = dr.net_of(buf, "OUT")
    bpos = dr.part(buf, (x, y - 0.5), top="+")
    n1 = _follower_loop(dr, pos_net, bpos, below=True)
    n2 = (x + 4.5, y - 0.5)
    dr.wire(pos_net, n1, n2)
    if pos_net in PORTS:
        dr.wire(pos_net, n2, (x + 4.5, y - 4.5))
        dr.port(pos_net, (x + 4.5, y - 4.5), "down")
    dpos = dr.part(diff, (x + 8.5, y), top="-")
    # + input: r3 from POS, r4 to ground
    sum_p = r3.nodes[1]
    dr.passive(r3, n2, (x + 7.5, y - 0.5), "below")
    n3 = (x + 8, y - 0.5)
    dr.wire(sum_p, (x + 7.5, y - 0.5), n3, dpos["+IN"])
    dr.passive(r4, n3, (x + 8, y - 3), "left")
    if r4.nodes[1] == GROUND:
        dr.ground((x + 8, y - 3))
    dr.hint(sum_p, r4, 0, -0.12, -0.12, "right", "top")
    # - input: r1 from REF, r2 feedback
    ref_net, sum_n = r1.nodes
    err = dr.net_of(diff, "OUT")
    p_ref = (x + 5.5, y + 0.5)
    dr.passive(r1, p_ref, (x + 7.5, y + 0.5), "above")
    n4 = (x + 8, y + 0.5)
    dr.wire(sum_n, (x + 7.5, y + 0.5), n4, dpos["-IN"])
    n5 = (x + 12, y)
    dr.passive(r2, (x + 8, y + 2.5), (x + 12, y + 2.5), "above")
    dr.wire(sum_n, n4, (x + 8, y + 2.5))
    dr.wire(err, dpos["OUT"], n5, (x + 12, y + 2.5))
    dr.hint(sum_n, r2, 0, -0.15, 0.0, "right", "center")
    dr.hint(err, r2, 1, 0.15, -0.35, "left", "top")
    if ref_net in PORTS:
        dr.wire(ref_net, p_ref, (x + 5.5, y + 4))
        dr.port(ref_net, (x + 5.5, y + 4), "up")
    dr.title(_TITLES["summing"], (x - 0.5, y + 4.6))
    return {xin: bpos["+IN"]}, {err: n5}


def _stage_integrator(dr, o):
    r, c, amp = dr.role("int.r"), dr.role("int.c"), dr.role("int.amp")
    if None in (r, c, amp):
        return {}, {}
    x, y = o
    err, n = r.nodes
    drive = c.nodes[1]
    pos, dn = _inverting(dr, r, c, amp, (x, y), -0.15)
    dr.hint(err, r, 0, 0.12, 0.12, "left", "bottom")
    iso = dr.role("drive.riso")
    if iso is not None and iso.nodes[0] == drive:
        # isolation resistor after the feedback tap: the cable sees R_iso
        end = _add(dn, 3.0, 0)
        dr.passive(iso, dn, end, "below", note="cable isolation")
        dr.hint(drive, iso, 0, 0.12, 0.12, "left", "bottom")
        dn, drive = end, iso.nodes[1]
    if drive in PORTS:
        dr.wire(drive, dn, _add(dn, 1.0, 0))
        dr.port(drive, _add(dn, 1.0, 0), "right")
    dr.title(_TITLES["integrator"], (x + 0.2, y + 3.3))
    _drive_clamp(dr, (x + 1.0, y + 8.0), (x + 1.0, y + 15.0))
    return {err: (x, y)}, {drive: dn}


def _drive_clamp(dr, o_hi, o_lo):
    """The DRIVE clamp above the integrator (limits.py): each clamp
    amplifier with r3 into its −input and r4 over it, r1 into its +input
    and r2 from there down; R_s from its output to the CA of its BAV199
    pair, one diode to int_n (named where it is drawn), the other to
    ground."""
    sides = {s: {k: dr.role(f"clamp_{s}.{k}") for k in ("r1", "r2", "r3", "r4", "rs", "amp",
                                                       "diode")}
             for s in ("hi", "lo")}
    if any(None in v.values() for v in sides.values()):
        return
    for side, (X, y0) in (("hi", o_hi), ("lo", o_lo)):
        c = sides[side]
        amp, p, n = c["amp"], c["r1"].nodes[1], c["r4"].nodes[0]
        pos = dr.part(amp, (X + 4, y0), top="-")
        # −input: r3 from the left, r4 above to the output
        N = (X + 3, y0 + 0.5)
        r3_far = (X, y0 + 0.5)
        dr.passive(c["r3"], *((r3_far, N) if c["r3"].nodes[1] == n else (N, r3_far)), "above")
        dr.wire(n, N, pos["-IN"])
        out = _add(pos["OUT"], 1.0, 0)
        dr.passive(c["r4"], (X + 3, y0 + 2.5), (out[0], y0 + 2.5), "above")
        dr.wire(n, N, (X + 3, y0 + 2.5))
        dr.wire(c["r4"].nodes[1], pos["OUT"], out, (out[0], y0 + 2.5))
        if GROUND in c["r3"].nodes:
            dr.ground(r3_far)
        # +input: r1 from drv_o, r2 down to ground or vref
        P = (X + 3, y0 - 0.5)
        dr.passive(c["r1"], (X, y0 - 0.5), P, "below")
        dr.wire(p, P, pos["+IN"])
        bot = (X + 3, y0 - 3.5)
        dr.passive(c["r2"], *((P, bot) if c["r2"].nodes[0] == p else (bot, P)), "left")
        if GROUND in c["r2"].nodes:
            dr.ground(bot)
        dr.hint(c["r1"].nodes[0], c["r1"], 0, -0.12, -0.12, "left", "top")
        # R_s to the diode pair: ground below (the resting diode), int_n above
        end = (out[0] + 3, y0)
        dr.passive(c["rs"], out, end, "above")
        diode = c["diode"]
        info = PARTS[diode.part]
        ca = (end[0] + 1.0, y0)
        dr.diode_pair(diode, ca, flip=diode.nodes[info.pins.index("K")] == GROUND)
        dr.wire(diode.nodes[info.pins.index("CA")], end, ca)


def _stage_supply(dr, o):
    caps = [c for c in dr.ckt.stage("supply") if c.kind == "C"]
    rails = []
    for c in caps:
        if c.nodes[0] not in rails:
            rails.append(c.nodes[0])
    x, y = o
    dr.title(_TITLES["supply"], (x - 0.6, y + 1.0))
    for row, rail in enumerate(rails):
        yr = y - 3.2 * row
        group = [c for c in caps if c.nodes[0] == rail]
        xs = [x + 1.5 + 2.6 * i for i in range(len(group))]
        dr.port(rail, (x, yr), "left")
        dr.wire(rail, (x, yr), *[(xi, yr) for xi in xs])
        for c, xi in zip(group, xs):
            parts = c.role.split(".")
            note = f"at {parts[1]}" if len(parts) == 3 and parts[0] == "dec" else (
                "bulk" if parts[0] == "bulk" else None)
            dr.passive(c, (xi, yr), (xi, yr - 1.5), "right", note=note)
            if c.nodes[1] == GROUND:
                dr.ground((xi, yr - 1.5))
    return {}, {}


# ---------------------------------------------------------------- fallback

def _leftovers(dr, comps, o):
    """Components no stage layout knows: in a row, every terminal named."""
    x, y = o
    for c in comps:
        if c.kind in ("R", "C"):
            p0, p1 = dr.passive(c, (x, y), (x, y - 2), "right")
            for i, p in enumerate((p0, p1)):
                if c.nodes[i] == GROUND:
                    dr.ground(p)
            x += 3.5
        else:
            pins = PARTS[c.part].pins
            h = 0.8 * len(pins)
            box = [(x + 0.5, y), (x + 2.5, y), (x + 2.5, y - h), (x + 0.5, y - h)]
            dr._shape(SegmentPoly([_pt(*p) for p in box], closed=True))
            for i, name in enumerate(pins):
                py = y - 0.4 - 0.8 * i
                dr._shape(Segment([_pt(x, py), _pt(x + 0.5, py)]))
                dr.terminal(c, i, (x, py), (-1, 0))
                dr.text(name, (x + 0.6, py), "left", "center", _FS_PIN, "pin", _TITLE)
            dr.bodies.append(Body(c.ref, tuple(_pt(*p) for p in box)))
            dr.drawn.append(c.ref)
            dr.text(c.label, (x + 0.5, y + 0.1), "left", "bottom", _FS_PART, "component",
                    ref=c.ref)
            x += 6.0


# ---------------------------------------------------------------- sheets

def _route(dr, net, a, b):
    a, b = _pt(*a), _pt(*b)
    if abs(a[1] - b[1]) < 1e-9 or abs(a[0] - b[0]) < 1e-9:
        dr.wire(net, a, b)
    else:
        xm = (a[0] + b[0]) / 2
        dr.wire(net, a, (xm, a[1]), (xm, b[1]), b)


def _join(dr, outputs, inputs):
    for net, p in outputs.items():
        if net in inputs:
            _route(dr, net, p, inputs[net])


def _full(dr):
    # the force path below the two in-amps of the bridge amplifier
    xp, ym = 0.0, 0.0
    yf = -9.0 - (_INA_B_DY - 2.0 if dr.role("ina.amp_b") is not None else 0.0)
    _, br_out = _stage_bridge(dr, (xp, ym))
    ba_in, ba_out = _stage_bridge_amp(dr, (xp + 6.5, ym))
    _join(dr, br_out, ba_in)
    _, fb_out = _stage_force_buffer(dr, (xp, yf))
    sg = next(iter(ba_out.values()), (xp + 11, ym))
    gl_in, gl_out = _gain(dr, "gain_l", (sg[0] + 1.5, sg[1]), title=_TITLES["scaling"])
    _join(dr, ba_out, gl_in)
    vf = next(iter(fb_out.values()), (xp + 7.5, yf - 0.5))
    gh_in, gh_out = _gain(dr, "gain_h", (vf[0] + 1.5, vf[1]))
    _join(dr, fb_out, gh_in)
    a = next(iter(gl_out.values()), (sg[0] + 5, sg[1] - 0.5))
    b = next(iter(gh_out.values()), (vf[0] + 5, vf[1] - 0.5))
    x0 = max(a[0], b[0]) + 1.5
    fl_in, fl_out = _stage_filter(dr, x0, a[1], b[1])
    _join(dr, gl_out, fl_in)
    _join(dr, gh_out, fl_in)
    xn = next(iter(fl_out.values()), (x0 + 3.5, a[1]))
    sm_in, sm_out = _stage_summing(dr, (xn[0] + 1.0, xn[1]))
    _join(dr, fl_out, sm_in)
    en = next(iter(sm_out.values()), (xn[0] + 13, xn[1]))
    it_in, _ = _stage_integrator(dr, (en[0] + 1.0, en[1]))
    _join(dr, sm_out, it_in)
    _stage_supply(dr, (x0 + 7.0, yf + 0.5))


def _stage_sheet(dr, key):
    if key == "force_buffer":
        _stage_force_buffer(dr, (0.0, 0.0))
    elif key == "bridge":
        _stage_bridge(dr, (0.0, 0.0))
    elif key == "bridge_amp":
        _stage_bridge_amp(dr, (0.0, 0.0))
    elif key == "scaling":
        _gain(dr, "gain_l", (0.0, 0.0), title="g_L: strain path")
        _gain(dr, "gain_h", (0.0, -9.0), title="g_H: force path")
    elif key == "filter":
        _stage_filter(dr, 0.0, 0.0, -4.0)
    elif key == "summing":
        _stage_summing(dr, (0.0, 0.0))
    elif key == "integrator":
        _stage_integrator(dr, (0.0, 0.0))
    elif key == "supply":
        _stage_supply(dr, (0.0, 0.0))


def _offboard_box(dr):
    if not dr.offboard_items:
        return
    xs = [p[0] for p in dr.offboard_items]
    ys = [p[1] for p in dr.offboard_items]
    x0, x1 = min(xs) - 0.35, max(xs) + 0.35
    y0, y1 = min(ys) - 0.35, max(ys) + 0.75
    x1 = min(x1, -0.45)       # left of the port column (x = 0)
    box = [_pt(x0, y0), _pt(x1, y0), _pt(x1, y1), _pt(x0, y1)]
    dr._shape(SegmentPoly(box, closed=True, color=_OFF, ls="--", lw=1))
    dr.outlines.extend(zip(box, box[1:] + box[:1]))
    dr.text("OFF BOARD", (x0 + 0.15, y1 - 0.15), "left", "top", _FS_NOTE, "note",
            _OFF)


def _name_nets(dr):
    """Give every cluster of every net but ground a name: at the first hint
    on it, else beside its first terminal. Returns the clusters."""
    points = [t.xy for t in dr.terminals] + dr.grounds + [p for _, p in dr.ports]
    points += [t.anchor for t in dr.texts if t.anchor is not None]
    cl = _Clusters(points, dr.wires)
    named = set()
    for t in dr.texts:
        if t.kind in ("net", "rail", "port"):
            named.add(cl.find(t.anchor))
    for g in dr.grounds:
        named.add(cl.find(g))
    by_term = {(t.ref, t.index): t for t in dr.terminals}
    for t in dr.terminals:
        if t.offboard or t.net == GROUND:
            continue
        root = cl.find(t.xy)
        if root in named:
            continue
        chosen = None
        for net, ref, idx, dx, dy, ha, va in dr.hints:
            h = by_term.get((ref, idx))
            if net == t.net and h is not None and cl.find(h.xy) == root:
                chosen = (h, dx, dy, ha, va)
                break
        if chosen is None:
            ux, uy = t.direction
            if abs(ux) >= abs(uy):
                chosen = (t, 0.12 * ux, 0.12, "left" if ux > 0 else "right", "bottom")
            else:
                chosen = (t, 0.12, 0.1 * uy, "left", "bottom" if uy > 0 else "top")
        h, dx, dy, ha, va = chosen
        dr.text(t.net, _add(h.xy, dx, dy), ha, va, _FS_NET, "net", _NET, net=t.net,
                anchor=h.xy)
        named.add(root)
    return cl


def _dots(dr):
    pts = {}
    for w in dr.wires:
        for p in (w.a, w.b):
            pts[p] = pts.get(p, 0) + 1
    for t in dr.terminals:
        pts[t.xy] = pts.get(t.xy, 0) + 1
    dots = []
    for p in sorted(pts):
        n = pts[p] + 2 * sum(1 for w in dr.wires
                             if p not in (w.a, w.b) and _on_segment(p, w.a, w.b))
        if n >= 3:
            dots.append(p)
            dr.d.add(elm.Dot(radius=0.09).at(p))
    return tuple(dots)


def _verify(dr, cl, sheet_name, external):
    """Drawn connectivity must be the netlist's: no shorts, no opens, and
    every net that continues elsewhere named on this sheet."""
    errors = []
    nets_of = {}
    for t in dr.terminals:
        nets_of.setdefault(cl.find(t.xy), set()).add(t.net)
    names_of = {}
    for t in dr.texts:
        if t.kind in ("net", "rail", "port"):
            names_of.setdefault(cl.find(t.anchor), set()).add(t.net)
    for g in dr.grounds:
        names_of.setdefault(cl.find(g), set()).add(GROUND)
    for root, nets in nets_of.items():
        if len(nets) > 1:
            errors.append(f"short between {sorted(nets)}")
        if root in names_of and names_of[root] != nets:
            errors.append(f"cluster of {sorted(nets)} named {sorted(names_of[root])}")
    clusters = {}
    for t in dr.terminals:
        clusters.setdefault(t.net, set()).add(cl.find(t.xy))
    for net, roots in clusters.items():
        if (len(roots) > 1 or net in external) and any(r not in names_of for r in roots):
            errors.append(f"net {net} is not named on every part of it")
    if errors:
        raise RuntimeError(f"schematic {sheet_name}: drawn connectivity differs from the "
                           "netlist: " + "; ".join(errors))


def _background(dr):
    """A white sheet under everything, wide enough for the texts as a
    browser's sans-serif font sets them (wider than schemdraw estimates)."""
    bb = dr.bbox()
    x0, y0, x1, y1 = bb.xmin, bb.ymin, bb.xmax, bb.ymax
    for t in dr.texts:
        b = text_box(t.xy, t.text, t.fontsize * 1.2, t.halign, t.valign)
        x0, y0, x1, y1 = min(x0, b[0]), min(y0, b[1]), max(x1, b[2]), max(y1, b[3])
    m = 0.4
    box = [_pt(x0 - m, y0 - m), _pt(x1 + m, y0 - m), _pt(x1 + m, y1 + m), _pt(x0 - m, y1 + m)]
    dr._shape(SegmentPoly(box, closed=True, color="white", fill="white", lw=0), zorder=0)


def draw(circuit, stage=None, design=None, title=None):
    """Draw ``circuit``: the whole channel, or one stage.

    Parameters
    ----------
    circuit : circuitgen.circuit.Circuit
        The channel, as synthesised.
    stage : str, optional
        A stage key of :data:`circuitgen.circuit.STAGES`; None draws the
        whole channel.
    design : circuitgen.design.Design, optional
        Only used to print the off-board sensors' values.
    title : str, optional
        A heading for the sheet.

    Returns
    -------
    Sheet
        The SVG text and the geometry it was drawn from.

    Raises
    ------
    RuntimeError
        If the drawn connectivity differs from ``circuit.nets()`` (a layout
        bug; nothing wrong is ever returned).
    """
    keys = [k for k, _ in STAGES]
    if stage is not None and stage not in keys:
        raise ValueError(f"unknown stage {stage!r}; stages: {', '.join(keys)}")
    old = schemdraw.svgconfig.text, schemdraw.svgconfig.useBatik
    # <text> elements (searchable, no font outlines needed) placed on the
    # alphabetic baseline: dominant-baseline is not honoured by every
    # renderer (librsvg ignores "hanging").
    schemdraw.svgconfig.text = "text"
    schemdraw.svgconfig.useBatik = True
    try:
        dr = _Drawer(circuit, design)
        dr.full = stage is None
        name = "schematic" if stage is None else f"schematic_{stage}"
        if stage is None:
            _full(dr)
        else:
            _stage_sheet(dr, stage)
        wanted = [c for c in circuit.components if stage is None or c.stage == stage]
        rest = [c for c in wanted if c.ref not in dr.drawn]
        if rest:
            ys = [p[1] for t in dr.terminals for p in (t.xy,)] or [0.0]
            _leftovers(dr, rest, (0.0, min(ys) - 4.0))
        drawn = set(dr.drawn)
        nets_here = {n for c in circuit.components if c.ref in drawn for n in c.nodes}
        elsewhere = {n for c in circuit.components if c.ref not in drawn for n in c.nodes}
        external = ((nets_here & elsewhere) | (nets_here & set(PORTS))) - {GROUND}
        if stage is None:
            external = set(nets_here & set(PORTS)) - {GROUND}
        _offboard_box(dr)
        cl = _name_nets(dr)
        _verify(dr, cl, name, external)
        dots = _dots(dr)
        head = title or ("circuitgen_channel: one channel, every stage" if stage is None
                         else f"circuitgen_channel: {_TITLES[stage]}")
        bb = dr.bbox()
        dr.text(head, (bb.xmin, bb.ymax + 0.6), "left", "bottom", _FS_TITLE + 2, "note", _BLACK)
        if stage is None:
            _legend(dr)
        _background(dr)
        svg = dr.d.get_imagedata("svg").decode("utf-8")
    finally:
        schemdraw.svgconfig.text, schemdraw.svgconfig.useBatik = old
    if not svg.startswith("<?xml"):
        svg = '<?xml version="1.0" encoding="UTF-8"?>\n' + svg
    if not svg.endswith("\n"):
        svg += "\n"
    return Sheet(name, svg, tuple(dr.drawn), tuple(dr.terminals), tuple(dr.wires),
                 tuple(dr.texts), tuple(dr.grounds), tuple(dr.ports), dots,
                 tuple(dr.bodies), tuple(dr.outlines))


def _legend(dr):
    bb = dr.bbox()
    x, y = bb.xmax - 17.0, bb.ymax + 2.4          # above the drawing, clear of it
    dr.text("Legend", (x, y + 0.6), "left", "bottom", _FS_NOTE + 1, "note", _TITLE)
    dr.d.add(elm.Dot(open=True, radius=0.12).at(_pt(x + 0.2, y)))
    dr.text("port of the channel subcircuit (netlist name beside it)", (x + 0.6, y), "left",
            "center", _FS_NOTE, "note")
    dr._shape(Segment([_pt(x, y - 0.7), _pt(x + 0.4, y - 0.7)], color=_OFF, ls="--"))
    dr.text("grey, dashed: off board, not part of the netlist", (x + 0.6, y - 0.7), "left",
            "center", _FS_NOTE, "note")
    dr.text("VCC", (x + 0.4, y - 1.4), "right", "center", _FS_RAIL, "note", _RAIL)
    dr.text("supply pin, joined by name to the VCC / VEE ports", (x + 0.6, y - 1.4), "left",
            "center", _FS_NOTE, "note")
    dr.text("A", (x + 0.4, y - 2.1), "right", "center", _FS_NET, "note", _NET)
    dr.text("net name as in the netlist; same name = same net", (x + 0.6, y - 2.1), "left",
            "center", _FS_NOTE, "note")


def render_svgs(syn):
    """The schematic files of a synthesis.

    Parameters
    ----------
    syn : circuitgen.synth.Synthesis

    Returns
    -------
    dict of str to str
        ``schematic.svg`` (the whole channel) and ``schematic_<stage>.svg``
        for every stage of :data:`~circuitgen.circuit.STAGES` that has
        components.
    """
    ckt = syn.circuit
    out = {"schematic.svg": draw(ckt, design=syn.design).svg}
    for key, _ in STAGES:
        if ckt.stage(key):
            out[f"schematic_{key}.svg"] = draw(ckt, stage=key, design=syn.design).svg
    return out
