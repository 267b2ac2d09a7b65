"""Engineering notation at the edges. Inside, every quantity is a float in SI.

SPICE reads ``M`` as milli, so mega is written ``Meg`` in netlists.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal

__all__ = ["spice_value", "eng", "short", "parse_value"]

_SPICE = [(1e12, "T"), (1e9, "G"), (1e6, "Meg"), (1e3, "k"), (1.0, ""),
          (1e-3, "m"), (1e-6, "u"), (1e-9, "n"), (1e-12, "p"), (1e-15, "f")]
_DISPLAY = {"Meg": "M", "u": "µ"}


def _split(x: float) -> tuple[float, str]:
    if x == 0:
        return 0.0, ""
    for scale, prefix in _SPICE:
        if abs(x) >= scale * 0.9999999:
            return x / scale, prefix
    return x / 1e-15, "f"


def _num(m: float, digits: int) -> str:
    s = f"{m:.{digits}g}"
    return s


def spice_value(x: float, digits: int = 4) -> str:
    """Format ``x`` for a SPICE netlist: ``12.7k``, ``100Meg``, ``1u``.

    >>> spice_value(12700.0), spice_value(1e8), spice_value(1e-6)
    ('12.7k', '100Meg', '1u')
    """
    m, p = _split(float(x))
    return _num(m, digits) + p


def eng(x: float, unit: str = "", digits: int = 4) -> str:
    """Format ``x`` for people: ``12.7 kΩ``, ``100 MΩ``, ``1 µF``.

    >>> eng(12700.0, "Ω"), eng(1e8, "Ω"), eng(1e-6, "F")
    ('12.7 kΩ', '100 MΩ', '1 µF')
    """
    m, p = _split(float(x))
    return f"{_num(m, digits)} {_DISPLAY.get(p, p)}{unit}".rstrip()


def short(x: float, digits: int = 4) -> str:
    """Compact label as printed on a schematic and in the BOM: ``12.7k``,
    ``100M``, ``1µ``, ``350``.

    >>> short(12700.0), short(1e8), short(1e-6), short(350.0)
    ('12.7k', '100M', '1µ', '350')
    """
    m, p = _split(float(x))
    return _num(m, digits) + _DISPLAY.get(p, p)


#: SPICE scale factors as (suffix, factor, power of ten), longest first so
#: ``meg`` and ``mil`` win over ``m`` (milli, as in every SPICE: ``1M`` is
#: 1e-3). ngspice 39 also reads ``µ``.
_SCALE = (("meg", "1", 6), ("mil", "25.4", -6), ("t", "1", 12), ("g", "1", 9),
          ("k", "1", 3), ("m", "1", -3), ("u", "1", -6), ("µ", "1", -6), ("n", "1", -9),
          ("p", "1", -12), ("f", "1", -15))
_NUMBER = re.compile(r"([+-]?(?:\d+\.?\d*|\.\d+))(?:e([+-]?\d+))?", re.IGNORECASE)


def parse_value(text: object) -> float:
    """Read a SPICE number as ngspice does; return a float in SI.

    A number (optional sign, decimal point, exponent ``e``), then an optional
    scale factor (case-insensitive): ``f`` 1e-15, ``p`` 1e-12, ``n`` 1e-9,
    ``u`` (or ``µ``) 1e-6, ``m`` 1e-3 (milli, also written ``M``), ``k``
    1e3, ``meg`` 1e6, ``g`` 1e9, ``t`` 1e12, ``mil`` 25.4e-6. Letters after
    it are ignored, as ngspice ignores a unit: ``12.7kOhm`` is 12.7 k.

    >>> parse_value("12.7k"), parse_value("100Meg"), parse_value("10n")
    (12700.0, 100000000.0, 1e-08)
    >>> parse_value("12.7kOhm"), parse_value("10uF"), parse_value("5V"), parse_value("1ohm")
    (12700.0, 1e-05, 5.0, 1.0)
    >>> parse_value("2M"), parse_value("1mil"), parse_value("-1.5E-9"), parse_value("1e3k")
    (0.002, 2.54e-05, -1.5e-09, 1000000.0)

    Anything else is a ValueError that names the text: no number at the
    start, a number that is not finite, or a character after the number
    that is not a letter (ngspice would ignore it; a value circuitgen
    writes never has one).

    >>> parse_value("infk")
    Traceback (most recent call last):
        ...
    ValueError: not a SPICE number: 'infk'
    >>> parse_value("1e999")
    Traceback (most recent call last):
        ...
    ValueError: not a finite SPICE number: '1e999'
    """
    s = str(text).strip()
    m = _NUMBER.match(s)
    rest = s[m.end():] if m else ""
    if not m or (rest and not rest.isalpha()):
        raise ValueError(f"not a SPICE number: {text!r}")
    factor, power = "1", int(m.group(2) or 0)
    low = rest.lower()
    for suffix, f, p in _SCALE:
        if low.startswith(suffix):
            factor, power = f, power + p
            break
    # exact in decimal, rounded once: "10u" is the float nearest 10e-6
    try:
        value = float((Decimal(m.group(1)) * Decimal(factor)).scaleb(power))
    except ArithmeticError:        # an exponent beyond decimal's range
        value = math.inf if power > 0 else 0.0
    if not math.isfinite(value):
        raise ValueError(f"not a finite SPICE number: {text!r}")
    return value
