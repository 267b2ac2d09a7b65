"""KiCad's symbol libraries, read with kiutils, and the project library of
the parts KiCad 6 lacks.

A schematic embeds a copy of every symbol it places (``lib_symbols``), so a
symbol is taken from ``/usr/share/kicad/symbols/<lib>.kicad_sym`` (the
Debian package ``kicad-symbols``; ``$KICAD6_SYMBOL_DIR`` elsewhere) once per
process. A derived symbol (``extends``, as ``REF5050ID`` extends
``REF5020AD``) is flattened into its parent's drawing and pins with its own
fields, as KiCad embeds it.

The project library draws each op-amp of :data:`pinout.PINOUTS` whose symbol
is the project's from that table: the usual triangle, +IN and -IN on the
left, OUT on the right, V+ above and V- below, each pin numbered with the
data sheet's pad, the package's other pads as hidden no-connect pins.
"""

from __future__ import annotations

import copy
import os
from functools import lru_cache
from pathlib import Path

from kiutils.items.common import Effects, Fill, Font, Justify, Position, Property, Stroke
from kiutils.items.syitems import SyPolyLine
from kiutils.symbol import Symbol, SymbolLib, SymbolPin
from kiutils.utils.sexpr import parse_sexp

from circuitgen.core.errors import KicadLibraryMissing
from circuitgen.emit.kicad.pinout import PINOUTS, PROJECT_LIB

__all__ = ["symbol_dir", "have_symbols", "library_symbol", "project_symbol", "project_library",
           "symbol_of"]


def symbol_dir() -> Path:
    """Where KiCad 6's standard symbol libraries are."""
    return Path(os.environ.get("KICAD6_SYMBOL_DIR", "/usr/share/kicad/symbols"))


def have_symbols() -> bool:
    """Whether KiCad's standard symbol libraries are installed here."""
    return (symbol_dir() / "Device.kicad_sym").is_file()


@lru_cache(maxsize=8)
def _library_text(lib: str) -> str:
    path = symbol_dir() / f"{lib}.kicad_sym"
    if not path.is_file():
        raise KicadLibraryMissing(f"KiCad symbol library {path} not found: install KiCad 6's "
                                  "libraries (Debian kicad-symbols; ./setup.sh --kicad) or set "
                                  "KICAD6_SYMBOL_DIR")
    return path.read_text(encoding="utf-8")


def _top_level(lib: str, name: str) -> Symbol:
    """The symbol ``name`` of ``lib`` as the file has it: its top-level
    ``(symbol ...)`` cut out by KiCad's own layout of the file (each one
    starts a line indented by two spaces) and parsed by kiutils, so that the
    2 MB Device library is not parsed whole for two symbols."""
    text = _library_text(lib)
    head = f'\n  (symbol "{name}"'
    start = text.find(head + " ")
    if start < 0:
        start = text.find(head + "\n")
    if start < 0:
        raise KicadLibraryMissing(f"symbol {name} not found in {symbol_dir() / lib}.kicad_sym")
    end = text.find('\n  (symbol "', start + 1)
    if end < 0:
        end = text.rstrip().rfind("\n)")
    return Symbol.from_sexpr(parse_sexp(text[start:end]))


@lru_cache(maxsize=64)
def _library_symbol(lib_id: str) -> Symbol:
    lib, name = lib_id.split(":", 1)
    sym = _top_level(lib, name)
    if sym.extends:
        flat = copy.deepcopy(_top_level(lib, sym.extends))
        flat.libId = name            # renames the units too
        flat.properties = sym.properties
        sym = flat
    sym.libraryNickname = lib
    return sym


def library_symbol(lib_id: str) -> Symbol:
    """The symbol ``Lib:Name`` of KiCad's standard libraries, flattened, named
    ``Lib:Name`` as a schematic embeds it (a copy: the caller may edit it)."""
    return copy.deepcopy(_library_symbol(lib_id))


def _font() -> Effects:
    return Effects(font=Font(width=1.27, height=1.27))


def _pin(number: str, name: str, kind: str, x: float, y: float, angle: float,
         hide: bool = False) -> SymbolPin:
    return SymbolPin(electricalType=kind, graphicalStyle="line",
                     position=Position(x, y, angle), length=2.54, name=name,
                     nameEffects=_font(), number=number, numberEffects=_font(), hide=hide)


def _prop(key: str, value: str, pid: int, x: float, y: float, hide: bool = False,
          justify: str | None = None) -> Property:
    eff = _font()
    eff.hide = hide
    eff.justify = Justify(horizontally=justify)
    return Property(key=key, value=value, id=pid, position=Position(x, y, 0), effects=eff)


def project_symbol(part: str) -> Symbol:
    """The project library's symbol of the op-amp ``part`` (named
    ``circuitgen:<part>`` as a schematic embeds it)."""
    p = PINOUTS[part]
    pads = p.pads
    sym = Symbol()
    sym.libId = part
    sym.inBom, sym.onBoard = True, True
    sym.pinNames, sym.pinNamesOffset = True, 0.254      # "+" and "-" inside the triangle
    sym.properties = [_prop("Reference", "U", 0, 3.81, 5.08, justify="left"),
                      _prop("Value", part, 1, 3.81, -5.08, justify="left"),
                      _prop("Footprint", "", 2, 0, -10.16, hide=True),
                      _prop("Datasheet", p.source, 3, 0, -12.7, hide=True)]
    body = Symbol()
    body.libId = f"{part}_0_1"
    body.graphicItems = [SyPolyLine(points=[Position(-5.08, 5.08), Position(5.08, 0),
                                            Position(-5.08, -5.08), Position(-5.08, 5.08)],
                                    stroke=Stroke(width=0.254), fill=Fill(type="background"))]
    pins = Symbol()
    pins.libId = f"{part}_1_1"
    pins.pins = [_pin(pads["+IN"], "+", "input", -7.62, 2.54, 0),
                 _pin(pads["-IN"], "-", "input", -7.62, -2.54, 0),
                 _pin(pads["OUT"], "~", "output", 7.62, 0, 180),
                 _pin(pads["V+"], "~", "power_in", -2.54, 7.62, 270),
                 _pin(pads["V-"], "~", "power_in", -2.54, -7.62, 90)]
    # hidden inside the body, each at its own point (pins on one point are joined)
    pins.pins += [_pin(pad, name, "no_connect", -2.54, 1.27 * (i - 1), 0, hide=True)
                  for i, (pad, name) in enumerate(sorted(p.unused.items()))]
    sym.units = [body, pins]
    return sym


def project_library(parts: list[str]) -> SymbolLib:
    """The project symbol library of ``parts`` (kicad/circuitgen.kicad_sym)."""
    lib = SymbolLib(version="20211014", generator="circuitgen")
    lib.symbols = [project_symbol(p) for p in parts]
    return lib


def symbol_of(lib_id: str) -> Symbol:
    """The symbol ``Lib:Name`` as a schematic embeds it: KiCad's, or the
    project library's for ``circuitgen:<part>``."""
    lib, name = lib_id.split(":", 1)
    if lib == PROJECT_LIB:
        sym = project_symbol(name)
        sym.libraryNickname = lib
        return sym
    return library_symbol(lib_id)
