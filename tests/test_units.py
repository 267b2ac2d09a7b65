"""circuitgen.units: SPICE numbers read as ngspice reads them, and the
formatters' output read back."""

import doctest

import numpy as np
import pytest

from circuitgen.core import units
from circuitgen.core.units import eng, parse_value, short, spice_value

# (text, value): the value worked out by hand from the SPICE scale factors
HAND = [
    ("12.7k", 12.7e3), ("12.7kOhm", 12.7e3), ("10uF", 10e-6), ("100Meg", 100e6),
    ("100MEG", 100e6), ("3.01", 3.01), ("1ohm", 1.0), ("5V", 5.0), ("2M", 2e-3),
    ("2m", 2e-3), ("1mil", 25.4e-6), ("1MILK", 25.4e-6), ("270n", 270e-9), ("6.8n", 6.8e-9),
    ("1u", 1e-6), ("1µ", 1e-6), ("4.7p", 4.7e-12), ("3f", 3e-15), ("2G", 2e9), ("1T", 1e12),
    ("-1.5E-9", -1.5e-9), ("+.5k", 500.0), ("5.", 5.0), ("1e3", 1000.0), ("1e+3", 1000.0),
    ("1e3k", 1e6), ("1a", 1.0), ("0", 0.0), ("  10k  ", 10e3), ("1e", 1.0),
]


@pytest.mark.parametrize("text,value", HAND)
def test_parse_value_by_hand(text, value):
    got = parse_value(text)
    assert isinstance(got, float)
    assert got == pytest.approx(value, rel=1e-15, abs=0.0), (text, got)


@pytest.mark.parametrize("text", ["", "   ", "k", "Meg", "infk", "inf", "nan", "NaN",
                                  "-", ".", "e3", "1 k", "1,5", "10k#", "1e999", "-1e999"])
def test_parse_value_refuses(text):
    with pytest.raises(ValueError) as e:
        parse_value(text)
    assert repr(text) in str(e.value)


def test_parse_value_reads_what_spice_value_writes():
    """Round trip over 30 decades: spice_value keeps 4 significant digits."""
    for x in np.logspace(-15, 14, 291):
        for sign in (1.0, -1.0):
            got = parse_value(spice_value(sign * x))
            assert abs(got / (sign * x) - 1) <= 5e-4, (x, spice_value(sign * x))
    for x in (12700.0, 1e8, 1e-6, 3.01, 350.0, 270e-9):
        assert parse_value(spice_value(x)) == x


@pytest.mark.ngspice
def test_parse_value_agrees_with_ngspice(ngspice):
    """Each text as a resistor fed 1 A: ngspice's node voltage is the value
    it read. (Texts ngspice reads differently from here are refused above.)"""
    texts = [t for t, _ in HAND if parse_value(t) > 0]
    lines = ["* how ngspice reads numbers"]
    for i, t in enumerate(texts):
        lines += [f"I{i} 0 n{i} DC 1", f"R{i} n{i} 0 {t.strip()}"]
    lines += [".op", ".end", ""]
    plots = ngspice.run("\n".join(lines))
    vec = next(v for n, v in plots if n.startswith("op"))
    for i, t in enumerate(texts):
        assert float(np.real(vec[f"n{i}"][0])) == pytest.approx(parse_value(t), rel=1e-12), t


def test_formatters_by_hand():
    assert [spice_value(v) for v in (12700.0, 1e8, 1e-6, 350.0, 6.8e-9, 3.01)] == \
        ["12.7k", "100Meg", "1u", "350", "6.8n", "3.01"]
    assert [short(v) for v in (12700.0, 1e8, 1e-6, 350.0, 6.8e-9)] == \
        ["12.7k", "100M", "1µ", "350", "6.8n"]
    assert eng(12700.0, "Ω") == "12.7 kΩ" and eng(270e-9, "F") == "270 nF"


def test_units_doctests_run_and_pass():
    """The docstring examples are tests (pytest also collects them with
    --doctest-modules); this fails if they stop being run or stop passing."""
    res = doctest.testmod(units, optionflags=doctest.ELLIPSIS)
    assert res.failed == 0
    assert res.attempted >= 8
