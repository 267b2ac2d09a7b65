"""Orderable parts (circuitgen.catalog) and the BOM's orderable columns:
every library part has an MPN; value codes against hand-written ones; over
the issue-9 grid every BOM line is filled, every MPN has its family's form
and decodes (an independent path) to the line's value and tolerance, the
filter and integrator capacitors are at most 1 µF with the dielectric their
value calls for, and α and f_c are realized as closely as before; the
worst-case dissipation by hand; the REF5050's NR capacitor in ngspice."""

import csv
import math
import re

import numpy as np
import pytest

from circuitgen.io.bom import ORDER_COLUMNS
from circuitgen.analysis.dissipation import resistor_dissipation_w
from circuitgen.model.catalog import ACTIVE, C0G_MAX_F, FAMILIES, NA, value_code_c, value_code_r
from circuitgen.emit.models import library
from circuitgen.model.parts import PARTS

#: with tests/test_dc_budget.py, which reads the same grid of syntheses
XDIST_GROUP = "grid"
#: the largest |error| of α and f_c over the grid before issue 9 (α at 30000:
#: 0.402 %; f_c: 0.091 %); the 1 µF limit costs f_c at 0.6 Hz 0.125 %
#: (681 kΩ × 390 nF, the best E96 × E12 pair with C ≤ 1 µF)
GRID_ERROR_PCT = 0.41
PRINTED = {"M": 1e6, "k": 1e3, "": 1.0, "µ": 1e-6, "n": 1e-9, "p": 1e-12}


def test_every_library_part_has_an_orderable_mpn():
    """A part added to parts.PARTS fails here until catalog.ACTIVE has it."""
    missing = sorted(set(PARTS) - set(ACTIVE))
    assert not missing, f"add {missing} to catalog.ACTIVE (MPN, package, source)"
    for name, (mpn, pkg, src) in ACTIVE.items():
        assert mpn and pkg and src, name


def test_value_codes_by_hand():
    # Vishay: three significant digits, the letter as the decimal point
    assert [value_code_r(v) for v in (3.01, 10.0, 350.0, 59e3, 100e3, 1e6, 100e6)] == \
        ["3R01", "10R0", "350R", "59K0", "100K", "1M00", "100M"]
    # EIA pF code: 270 nF = 27 × 10^4 pF, 1 µF = 10 × 10^5 pF
    assert [value_code_c(v) for v in (1e-9, 6.8e-9, 270e-9, 1e-6, 10e-6)] == \
        ["102", "682", "274", "105", "106"]


def _value(text):
    m = re.fullmatch(r"(\d+(?:\.\d+)?) ([Mkµnp]?)(Ω|F)", text)
    return float(m.group(1)) * PRINTED[m.group(2)], m.group(3)


@pytest.fixture(scope="module")
def built(grid_syntheses):
    """The grid's syntheses (conftest.GRID) and BOMs (bom.csv is bom_csv of
    the circuit: the schematic and the other files of a build are not needed
    here)."""
    from circuitgen.io.bom import bom_csv
    return {key: (syn, list(csv.DictReader(bom_csv(syn.circuit).splitlines())))
            for key, syn in grid_syntheses.items()}


def test_grid_bom_lines_are_filled_and_mpns_decode(built):
    for key, (syn, rows) in built.items():
        for row in rows:
            assert all(row[c].strip() for c in ORDER_COLUMNS), (key, row)
            refs = row["references (per channel)"].split()
            kind = syn.circuit[refs[0].split("/")[0]].kind      # the trimmer: "R17/R18"
            if kind == "U":
                assert row["mpn"] == ACTIVE[row["part"]][0], row
                continue
            fams = [f for f in FAMILIES.values() if re.fullmatch(f.pattern, row["mpn"])]
            assert len(fams) == 1, (key, row["mpn"])
            fam = fams[0]
            value, unit = _value(row["value"])
            got, tol = fam.decode(row["mpn"])
            assert unit == {"R": "Ω", "C": "F"}[fam.kind] and fam.kind == kind
            assert math.isclose(got, value, rel_tol=1e-9), (row["mpn"], got, value)
            line_tol = float(row["tolerance"].strip("±% ")) / 100
            assert tol <= line_tol * (1 + 1e-9), (row["mpn"], tol, line_tol)
            if kind == "R":
                assert float(row["power_w"]) > 0 and float(row["tcr_ppm_per_k"]) > 0
                assert row["voltage_v"] == row["dielectric"] == NA
            else:
                assert float(row["voltage_v"]) >= 1.25 * 2 * syn.design.board.supply_v
                assert row["tcr_ppm_per_k"] == row["power_w"] == NA


def test_grid_signal_capacitors_and_their_dielectric(built):
    for key, (syn, rows) in built.items():
        by_ref = {r: row for row in rows for r in row["references (per channel)"].split()}
        for c in syn.circuit.components:
            if c.kind != "C" or c.stage not in ("filter", "integrator"):
                continue
            assert 1e-9 * 0.999 <= c.value <= 1e-6 * 1.001, (key, c)
            want = "C0G" if c.value <= C0G_MAX_F * 1.001 else "film, polypropylene (PP)"
            assert by_ref[c.ref]["dielectric"] == want, (key, c.ref, by_ref[c.ref]["dielectric"])
        r = syn.realized
        # α and f_c from the values alone, by hand: k_pos/(R_i C_i), 1/(2π R C)
        by = syn.circuit.by_role
        fc = 1 / (2 * math.pi * by("filter.r").value * by("filter.c").value)
        alpha = 1 / (by("int.r").value * by("int.c").value)        # k_pos = 1 (matched)
        assert abs(fc / key[1] - 1) * 100 <= GRID_ERROR_PCT, (key, fc)
        assert abs(alpha / key[0] - 1) * 100 <= GRID_ERROR_PCT + 0.05, (key, alpha)
        assert abs(r["fc"]["error_pct"]) <= GRID_ERROR_PCT


def test_bulk_and_reference_capacitors(ref_build):
    _, syn = ref_build
    ckt = syn.circuit
    bulk = {c.nodes[0]: c.value for c in ckt.stage("supply") if c.role.startswith("bulk.")}
    assert bulk == {"VCC": 10e-6, "VEE": 10e-6}
    ref = ckt.by_role("exc.ref")
    nr_net = ref.nodes[PARTS[ref.part].pins.index("TRIM/NR")]
    nr = [c for c in ckt.components if c.kind == "C" and set(c.nodes) == {nr_net, "0"}]
    assert [c.value for c in nr] == [1e-6]
    assert ckt.by_role("exc.cref").value == 4.7e-6
    p = PARTS[ref.part]
    assert p.cout_min_f <= 4.7e-6 <= p.cout_max_f


def test_worst_case_dissipation_by_hand(ref_build):
    """Hand bounds for the reference board (±15 V, 0.1 V swing): err.r1 10 kΩ
    from REF (±14.9 V) to sum_n (= sum_p = (POS + REFN)/2, ±7.95 V with REFN,
    the REF source's ground, within ±1 V of the board's): 22.85²/10k;
    a dummy 350 Ω at V_b/2 = 2.5 V: 2.5²/350; the integrator resistor from
    ERR (±14.9 V) to its virtual ground."""
    _, syn = ref_build
    ckt = syn.circuit
    p = resistor_dissipation_w(ckt, 15.0)
    assert p[ckt.by_role("err.r1").ref] == pytest.approx(22.85 ** 2 / 10e3, rel=1e-6)
    assert p[ckt.by_role("bridge.dummy1").ref] == pytest.approx(2.5 ** 2 / 350, rel=1e-6)
    ri = ckt.by_role("int.r").value
    assert p[ckt.by_role("int.r").ref] == pytest.approx(14.9 ** 2 / ri, rel=1e-6)
    assert max(p.values()) <= 0.5 * 0.125
    # no DC flows into the force sensor (a capacitance) or the filter's
    # capacitor, nor into a follower's input: R_limit, R_pin, the bias and
    # the filter resistor dissipate nothing in operation
    for role in ("force.rlimit", "force.rpin", "force.rbias", "filter.r"):
        assert p[ckt.by_role(role).ref] == 0.0, role


def _ref_deck(c_nr):
    nr = [f"CNR nr 0 {c_nr:g}"] if c_nr else ["RNRLEAK nr 0 1e15 noisy=0"]
    return "\n".join(["* REF5050 NR test", library([PARTS["REF5050"]]),
                      "VIN vin 0 DC 15 AC 1", "XU vin out 0 nr REF5050", "COUT out 0 4.7u", *nr,
                      ".noise v(out) VIN dec 100 0.1 10k 1", ".end", ""])


def _rms(f, n, lo, hi):
    sel = (f >= lo * 0.999) & (f <= hi * 1.001)
    return math.sqrt(np.trapezoid(n[sel] ** 2, f[sel]))


@pytest.mark.ngspice
def test_reference_noise_with_and_without_the_nr_capacitor(ngspice):
    """Datasheet: 3 µV p-p/V over 0.1–10 Hz without C_NR (15 µV p-p at 5 V,
    p-p = 6.6 × RMS); with 1 µF at TRIM/NR the output noise over 0.1 Hz–
    10 kHz falls by the part's nr_noise_ratio (2.5×); integrated here from
    ngspice's spectra with numpy, not with the part's formulas."""
    p = PARTS["REF5050"]
    spectra = {}
    for c in (0.0, p.c_nr_f):
        sp = next(v for n, v in ngspice.run(_ref_deck(c)) if "onoise_spectrum" in v)
        spectra[c] = (np.real(sp["frequency"]), np.real(sp["onoise_spectrum"]))
    f, n0 = spectra[0.0]
    _, n1 = spectra[p.c_nr_f]
    pp = 6.6 * _rms(f, n0, 0.1, 10.0)
    assert pp == pytest.approx(3e-6 * 5.0, rel=0.03)
    ratio = _rms(f, n0, 0.1, 10e3) / _rms(f, n1, 0.1, 10e3)
    assert ratio == pytest.approx(2.5, rel=0.03)
    # the filter is R_NR·C_NR: well above it only the output amplifier is left
    assert float(np.interp(5e3, f, n1)) == pytest.approx(p.en_amp_v, rel=0.05)


def test_a_role_without_a_catalog_entry_is_loud(ref_build):
    """A component a later change adds with a role catalog.ROLE_FAMILIES does
    not know: its BOM line says MISSING (and names the table), the others
    stay orderable."""
    from circuitgen.io.bom import bom_csv
    from circuitgen.model.circuit import Component
    _, syn = ref_build
    extra = Component(ref="R99", kind="R", nodes=("DRIVE", "0"), stage="integrator",
                      role="drive.unknown", value=49.9, series="E96", tolerance=0.01)
    rows = list(csv.DictReader(bom_csv(syn.circuit.added(extra)).splitlines()))
    bad = [r for r in rows if r["mpn"].startswith("MISSING")]
    assert [r["references (per channel)"] for r in bad] == ["R99"]
    assert "drive.unknown" in bad[0]["mpn"] and "ROLE_FAMILIES" in bad[0]["mpn"]
