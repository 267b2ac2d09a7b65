"""Engineering notation at the edges. Inside, every quantity is a float in SI.

SPICE reads ``M`` as milli, so mega is written ``Meg`` in netlists.
"""

import math

__all__ = ["spice_value", "eng", "short", "parse_value"]

_SPICE = [(1e12, "T"), (1e9, "G"), (1e6, "Meg"), (1e3, "k"), (1.0, ""),
          (1e-3, "m"), (1e-6, "u"), (1e-9, "n"), (1e-12, "p"), (1e-15, "f")]
_DISPLAY = {"Meg": "M", "u": "µ"}


def _split(x):
    if x == 0:
        return 0.0, ""
    for scale, prefix in _SPICE:
        if abs(x) >= scale * 0.9999999:
            return x / scale, prefix
    return x / 1e-15, "f"


def _num(m, digits):
    s = f"{m:.{digits}g}"
    return s


def spice_value(x, digits=4):
    """Format ``x`` for a SPICE netlist: ``12.7k``, ``100Meg``, ``1u``.

    >>> spice_value(12700.0), spice_value(1e8), spice_value(1e-6)
    ('12.7k', '100Meg', '1u')
    """
    m, p = _split(float(x))
    return _num(m, digits) + p


def eng(x, unit="", digits=4):
    """Format ``x`` for people: ``12.7 kΩ``, ``100 MΩ``, ``1 µF``.

    >>> eng(12700.0, "Ω"), eng(1e8, "Ω"), eng(1e-6, "F")
    ('12.7 kΩ', '100 MΩ', '1 µF')
    """
    m, p = _split(float(x))
    return f"{_num(m, digits)} {_DISPLAY.get(p, p)}{unit}".rstrip()


def short(x, digits=4):
    """Compact label as printed on a schematic and in the BOM: ``12.7k``,
    ``100M``, ``1µ``, ``350``.

    >>> short(12700.0), short(1e8), short(1e-6), short(350.0)
    ('12.7k', '100M', '1µ', '350')
    """
    m, p = _split(float(x))
    return _num(m, digits) + _DISPLAY.get(p, p)


_PARSE = {"t": 1e12, "g": 1e9, "meg": 1e6, "k": 1e3, "m": 1e-3, "u": 1e-6,
          "µ": 1e-6, "n": 1e-9, "p": 1e-12, "f": 1e-15}


def parse_value(text):
    """Read a SPICE-style value: ``'12.7k'`` -> 12700.0, ``'100Meg'`` -> 1e8.

    >>> parse_value("12.7k"), parse_value("100Meg"), parse_value("10n")
    (12700.0, 100000000.0, 1e-08)
    """
    s = str(text).strip().lower()
    for suffix in ("meg", "t", "g", "k", "m", "u", "µ", "n", "p", "f"):
        if s.endswith(suffix):
            return float(s[: -len(suffix)]) * _PARSE[suffix]
    value = float(s)
    if not math.isfinite(value):
        raise ValueError(text)
    return value
