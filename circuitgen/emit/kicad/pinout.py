"""Which KiCad symbol and footprint each part of the channel is, and which
pad each of its SPICE terminals lands on.

The pad of every terminal comes from the part's data sheet (its pin
configuration table), cited next to it: a symbol library's pin *names* are
not a pinout source (KiCad 6's ``Diode:BAV99`` names its pins K, A, K while
its pad 1 is the anode of D1; the drawing is right, the names are not). The
terminal order is the SPICE subcircuit's (``circuitgen.model.parts``
``pins``, the order of models.lib's ``.subckt`` lines and of channel.cir's
``X`` lines).

>>> PINOUTS["OPA192"].pads["+IN"], PINOUTS["AD8429"].pads["RG2"]
('3', '3')
>>> footprint_for("R", "0805")
'Resistor_SMD:R_0805_2012Metric'
"""

from __future__ import annotations

from dataclasses import dataclass

from circuitgen.core.errors import CatalogError
from circuitgen.model.parts import PARTS

__all__ = ["Pinout", "PINOUTS", "TRIMMER_PADS", "PASSIVE_PADS", "FOOTPRINTS", "footprint_for",
           "PROJECT_LIB", "pinout_of"]

#: The project symbol library's nickname (kicad/<PROJECT_LIB>.kicad_sym)
PROJECT_LIB = "circuitgen"


@dataclass(frozen=True)
class Pinout:
    """One active part: its symbol (``lib:name``; the project library's for
    a part KiCad 6's libraries lack), its pads by SPICE terminal name, the
    data sheet those pads are from, and the package's other pads (not
    connected) with their data-sheet names (the project symbol draws them)."""

    symbol: str
    pads: dict[str, str]
    source: str
    unused: dict[str, str]


_SOIC8_OPAMP = {"+IN": "3", "-IN": "2", "OUT": "6", "V+": "7", "V-": "4"}

#: Every active part of circuitgen.model.parts, by name.
PINOUTS: dict[str, Pinout] = {
    "OPA140": Pinout(
        f"{PROJECT_LIB}:OPA140", dict(_SOIC8_OPAMP),
        "TI SBOS498 (OPA140, OPA2140, OPA4140), Pin Configuration and Functions, "
        "D (SOIC-8), OPA140: 1 NC, 2 -IN, 3 +IN, 4 V-, 5 NC, 6 OUT, 7 V+, 8 NC",
        {"1": "NC", "5": "NC", "8": "NC"}),
    "OPA192": Pinout(
        f"{PROJECT_LIB}:OPA192", dict(_SOIC8_OPAMP),
        "TI SBOS620 (OPA192, OPA2192, OPA4192), Pin Configuration and Functions, "
        "D (SOIC-8), OPA192: 1 NC, 2 -IN, 3 +IN, 4 V-, 5 NC, 6 OUT, 7 V+, 8 NC",
        {"1": "NC", "5": "NC", "8": "NC"}),
    "AD8429": Pinout(
        "Amplifier_Instrumentation:AD8429BRZ",
        {"+IN": "4", "-IN": "1", "RG1": "2", "RG2": "3", "REF": "6", "OUT": "7", "V+": "8",
         "V-": "5"},
        "ADI AD8429 data sheet Rev. 0, Pin Configuration and Function Descriptions "
        "(8-lead SOIC): 1 -IN, 2 RG, 3 RG, 4 +IN, 5 -VS, 6 REF, 7 VOUT, 8 +VS",
        {}),
    "REF5050": Pinout(
        "Reference_Voltage:REF5050ID",
        {"VIN": "2", "OUT": "6", "GND": "4", "TRIM/NR": "5"},
        "TI SBOS410 (REF50xx), Pin Configuration and Functions, D (SO-8): 1 DNC, 2 VIN, "
        "3 TEMP, 4 GND, 5 TRIM/NR, 6 VOUT, 7 NC, 8 DNC",
        {"1": "DNC", "3": "TEMP", "7": "NC", "8": "DNC"}),
    "BAV199": Pinout(
        "Diode:BAV99",
        {"A": "1", "K": "2", "CA": "3"},
        "Nexperia BAV199 product data sheet, Pinning (SOT23): 1 anode (diode 1), "
        "2 cathode (diode 2), 3 cathode (diode 1) and anode (diode 2); the pinning and "
        "the series pair of KiCad's BAV99 symbol (Nexperia BAV99: the same)",
        {}),
}

#: The bridge trimmer (Bourns 3296W): one part, two components in the circuit
#: (roles trim.upper: end → wiper, trim.lower: wiper → end). Pads by the
#: Bourns 3296 data sheet (product dimensions: terminals 1, 2 = wiper, 3),
#: as (role, terminal index) → pad.
TRIMMER_PADS = {("trim.upper", 0): "1", ("trim.upper", 1): "2", ("trim.lower", 0): "2",
                ("trim.lower", 1): "3"}

#: A resistor's or capacitor's terminals (netlist order) → pads: unpolarised
#: two-terminal parts (thin film, foil, C0G/X7R ceramic, polypropylene film),
#: so either order is right; this one is fixed so the netlist reads back.
PASSIVE_PADS = ("1", "2")

#: (kind, the BOM's package column) → KiCad 6 standard footprint. Radial
#: leaded: the Vishay Z201 foil resistor (0.150 in = 3.81 mm lead spacing;
#: KiCad 6 has no two-pad resistor footprint of that pitch: the box resistor of
#: the nearest body, 5.08 mm, leads formed, docs/kicad.md); the Panasonic ECW-F
#: film capacitor, 10 mm pitch (body 13 × 6 mm taken from KiCad's FKS3 family,
#: to be checked against the ECW-F drawing of the value).
FOOTPRINTS: dict[tuple[str, str], str] = {
    ("R", "0603"): "Resistor_SMD:R_0603_1608Metric",
    ("R", "0805"): "Resistor_SMD:R_0805_2012Metric",
    ("R", "1206"): "Resistor_SMD:R_1206_3216Metric",
    ("C", "0603"): "Capacitor_SMD:C_0603_1608Metric",
    ("C", "0805"): "Capacitor_SMD:C_0805_2012Metric",
    ("C", "1206"): "Capacitor_SMD:C_1206_3216Metric",
    ("C", "1210"): "Capacitor_SMD:C_1210_3225Metric",
    ("R", "radial leaded (0.150 in lead spacing)"): "Resistor_THT:R_Box_L8.4mm_W2.5mm_P5.08mm",
    ("C", "radial, 10 mm pitch"): "Capacitor_THT:C_Rect_L13.0mm_W6.0mm_P10.00mm_FKS3_FKP3_MKS4",
    ("R", "through hole, 3/8 in square, top adjust"):
        "Potentiometer_THT:Potentiometer_Bourns_3296W_Vertical",
    ("U", "SOIC-8"): "Package_SO:SOIC-8_3.9x4.9mm_P1.27mm",
    ("U", "SOT23"): "Package_TO_SOT_SMD:SOT-23",
}


def footprint_for(kind: str, package: str) -> str:
    """The KiCad footprint of a ``kind`` (R, C, U) part in the BOM's
    ``package``; a CatalogError naming both if the table has none."""
    try:
        return FOOTPRINTS[(kind, package)]
    except KeyError:
        known = ", ".join(sorted({p for k, p in FOOTPRINTS if k == kind}))
        raise CatalogError(f"no KiCad footprint for a {kind} part in package {package!r} "
                           f"(circuitgen/emit/kicad/pinout.py FOOTPRINTS has: {known})") from None


def pinout_of(part: str) -> Pinout:
    """The pinout of the library part ``part``; a CatalogError naming it if
    the table has none or it does not give one pad to each SPICE terminal."""
    p = PINOUTS.get(part)
    pins = PARTS[part].pins if part in PARTS else ()
    if p is None or set(p.pads) != set(pins) or len(set(p.pads.values())) != len(p.pads):
        raise CatalogError(f"part {part}: no KiCad pinout giving one pad to each of its "
                           f"terminals {' '.join(pins)} (circuitgen/emit/kicad/pinout.py "
                           "PINOUTS)")
    return p
