"""The schematic drawer: one channel's Circuit drawn as SVG with schemdraw.

The drawing is made from the same :class:`~circuitgen.model.circuit.Circuit`
the netlist and the BOM are written from; nothing about the board is
described a second time. Each stage has a layout function (:mod:`.layouts`)
that places the stage's components by their *role* (``force.amp``,
``gain_l.rf``, ...) with the symbols of :mod:`.symbols`, and takes every net
name from the components' ``nodes``. Wires are drawn only between terminals
the layout joins; every net is then named at one of its terminals, ports get
an open circle with their netlist name, and the result is checked
geometrically against :meth:`Circuit.nets` before the SVG is returned
(:mod:`.sheet`). The geometry records are in :mod:`.records`.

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

from circuitgen.emit.schematic.records import (
    CHAR_EM, GROUND, PT_PER_UNIT, Body, Sheet, Terminal, Text, Wire, text_box)
from circuitgen.emit.schematic.sheet import draw, render_svgs

__all__ = ["PT_PER_UNIT", "CHAR_EM", "GROUND", "Terminal", "Wire", "Text", "Body",
           "Sheet", "draw", "render_svgs", "text_box"]
