"""Issue 19, the board around the channel: supplies against the parts'
absolute maxima, the port contract in design.json."""

import io
import json

import pytest

from circuitgen.cli import main
from circuitgen.model.circuit import PORTS
from circuitgen.model.design import Design, validate
from circuitgen.model.parts import SUPPLY_RATINGS
from dataclasses import replace


def _build(argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(["build", "--no-verify", "--alpha", "7700", "--fc", "10"] + argv,
                stdout=out, stderr=err)
    return code, [ln for ln in err.getvalue().splitlines() if ln.strip()]


@pytest.mark.parametrize("supply,part,limit", [("18", "AD8429", "±18 V"),
                                                ("19.5", "AD8429", "±18 V")])
def test_a_supply_at_an_absolute_maximum_is_refused(tmp_path, supply, part, limit):
    """The AD8429's ±18 V (ADI data sheet) and the REF5050's 18 V input
    (TI SBOS410) are both reached at ±18 V: refused, naming the part and
    its limit, nothing written."""
    out = tmp_path / "b"
    code, err = _build(["--supply", supply, "--out", str(out)])
    assert code == 2 and len(err) == 1, err
    assert f"supply = {float(supply):g} V" in err[0] and part in err[0] and limit in err[0]
    assert "< 18 V" in err[0]                     # the accepted range
    assert not out.exists()


@pytest.mark.parametrize("supply", ["0", "-15", "5"])
def test_a_supply_too_low_is_one_clean_line(tmp_path, supply):
    """Issue 18: --supply 0 / -15 said 'within ±-16 V × plant.hv_gain':
    now one line naming the supply's value and the accepted range."""
    code, err = _build(["--supply", supply, "--out", str(tmp_path / "b")])
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"circuitgen: error: supply = {float(supply):g} V")
    assert "6 V ≤ supply < 18 V" in err[0] and "±-" not in err[0]


def test_every_rating_is_below_the_refused_supply():
    """Each rating, taken as a ± rail, is at least where validate starts to
    refuse (the lowest of them, the AD8429's and REF5050's 18 V): a supply
    just below it is accepted, at it refused."""
    lowest = min(r.max_rail_v for r in SUPPLY_RATINGS.values())
    assert lowest == 18.0
    assert SUPPLY_RATINGS["OPA192"].max_rail_v == 20.0      # 40 V across the rails
    validate(replace(Design(alpha=7700.0, fc_hz=10.0),
                     board=replace(Design().board, supply_v=17.5)))
    with pytest.raises(ValueError, match="REF5050|AD8429"):
        validate(replace(Design(alpha=7700.0, fc_hz=10.0),
                         board=replace(Design().board, supply_v=18.0)))


def test_design_json_describes_the_ports_in_order(ref_build):
    """design.json ``ports``: name, description and rest for each port of
    the subcircuit, the nine in their order first, as channel.cir has them."""
    folder, _ = ref_build
    ports = json.loads((folder / "design.json").read_text())["ports"]
    names = [p["name"] for p in ports]
    assert names[:9] == ["REF", "FSENSE", "SGP", "SGN", "SGEXC", "DRIVE", "POS", "VCC", "VEE"]
    assert tuple(names) == PORTS
    sub = next(ln for ln in (folder / "channel.cir").read_text().splitlines()
               if ln.startswith(".subckt"))
    assert sub.split()[2:] == names
    for p in ports:
        assert set(p) == {"name", "description", "rest"} and p["description"]
        assert p["rest"] is None or p["rest"] == "0" or p["rest"] in names
    assert ports[0]["rest"] == "0"                # REF rests at 0 V
