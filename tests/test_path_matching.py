"""Issue 19, items 3 and 4: the sensors' sensitivity tolerances, the path
trim that covers them, their draw in the Monte Carlo, and the open-gauge
FAULT output (ngspice)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from circuitgen.core.errors import ParameterError
from circuitgen.model.design import Design, validate


@pytest.mark.parametrize("key, value", [("force", -0.01), ("strain", 0.25)])
def test_sensitivity_tolerance_is_refused_outside_its_range(key, value):
    d = Design()
    d = replace(d, **{key: replace(getattr(d, key), sensitivity_tolerance=value)})
    with pytest.raises(ParameterError) as e:
        validate(d)
    msg = str(e.value)
    assert f"{key}.sensitivity_tolerance" in msg and "[0, 0.2]" in msg


def test_tolerances_are_echoed_in_design_json(ref_build):
    import json
    out, _ = ref_build
    rec = json.loads((out / "design.json").read_text(encoding="utf-8"))
    assert rec["inputs"]["force"]["sensitivity_tolerance"] == 0.05
    assert rec["inputs"]["strain"]["sensitivity_tolerance"] == 0.02
    assert rec["path_trim"]["range_pct"] >= 7.0


def test_path_trim_covers_the_combined_worst_case_by_hand(ref_build):
    """The reference (force 5 %, strain 2 %): the g_H stage 1 + R_f/(R_g +
    x) with the trimmer x from 0 to its −10 % end reaches ≥ 7 % both ways
    from mid, one ±0.05 % adjustability step of it moves the gain ≤ 0.1 %;
    the required reach by hand: 1.02/0.95 × (1 + 0.577 %) − 1 = 7.99 %."""
    from circuitgen.analysis.path_trim import path_trim
    out, syn = ref_build
    ckt = syn.circuit
    rf, rg, trim = (ckt.value(r) for r in ("gain_h.rf", "gain_h.rg", "gain_h.trim"))
    assert ckt.by_role("gain_h.trim").tolerance is None      # a setting, not a corner

    def g(x):
        return 1 + rf / (rg + x)
    rp = 2 * trim                      # the part: twice its mid setting
    mid = g(trim)
    ends = g(0.0) / mid - 1, g(0.9 * rp) / mid - 1
    assert min(abs(e) for e in ends) >= 0.07
    step = 0.0005 * rp
    assert abs(g(0.0) - g(step)) / mid <= 0.001
    need = 1.02 / 0.95 * 10 ** (0.05 / 20) - 1
    assert need == pytest.approx(0.0799, abs=1e-4)
    pt = path_trim(syn.design, ckt)
    assert pt["required_pct"] == pytest.approx(100 * need)
    assert pt["range_pct"] == pytest.approx(100 * min(abs(e) for e in ends))
    assert pt["range_pct"] >= pt["required_pct"]


def test_a_trim_too_small_fails_its_check(ref_build):
    """The trimmer at a tenth of its value: its reach (≈ 2 %) is under the
    7.99 % required, and path_trim.range_pct would fail."""
    from circuitgen.analysis.path_trim import path_trim
    _, syn = ref_build
    ckt = syn.circuit
    t = ckt.by_role("gain_h.trim")
    small = ckt.with_values({t.ref: t.ohms_or_farads / 10})
    pt = path_trim(syn.design, small)
    assert pt["range_pct"] < 0.5 * pt["required_pct"]


def test_montecarlo_spread_of_the_mismatch_shows_the_sensitivities(ref_build):
    """The untrimmed path mismatch over 1500 draws: its variance with the
    tolerances (5 %, 2 %) less its variance without them is, by hand,
    σ_f² + σ_s² with σ = t/3 × 0.98658 (the normal truncated at 3σ) to first
    order: 1.77 % combined. The parts' values of a run are the same drawn
    with or without the sensors."""
    from circuitgen.montecarlo.run_figures import as_built_figures
    from circuitgen.montecarlo.sampling import (SIGMA_TRUNCATED, draw_runs, sensor_tolerances,
                                                untrimmed_mismatch)
    _, syn = ref_build
    d, ckt = syn.design, syn.circuit
    runs = 1500
    with_s = draw_runs(ckt, runs, 3, sensor_tolerance=sensor_tolerances(0.05, 0.02))
    without = draw_runs(ckt, runs, 3)
    assert all(a.values == b.values for a, b in zip(with_s, without))
    pm = [as_built_figures(d, ckt.with_values(dr.values), 7700.0)[1]["path_mismatch"]
          for dr in without]
    x_with = np.array([untrimmed_mismatch(p, dr.sensors) for p, dr in zip(pm, with_s)])
    x_without = np.array([untrimmed_mismatch(p, dr.sensors) for p, dr in zip(pm, without)])
    assert np.array_equal(x_without, np.array(pm))
    hand = (0.05 / 3 * SIGMA_TRUNCATED) ** 2 + (0.02 / 3 * SIGMA_TRUNCATED) ** 2
    got = float(np.var(x_with) - np.var(x_without))
    assert math.sqrt(hand) == pytest.approx(0.0177, abs=2e-4)
    assert got == pytest.approx(hand, rel=0.12)
    assert np.std(x_with) > 5 * np.std(x_without)


@pytest.mark.ngspice
def test_open_gauge_trips_fault_and_a_cut_sense_resistor_fails(ref_build, tmp_path):
    """ngspice, deck fault_open: FAULT ≈ V_s − 0.1 V − V_F (14.0–14.5 V) with
    gauge 1, gauge 2 or both open, ≈ 0 with the bridge whole; with the
    comparator's sense resistor from the in-amp open, nothing trips it and
    the open-gauge checks fail."""
    from circuitgen.io.readback import read_build
    from circuitgen.sim.simulate import simulate
    from circuitgen.verify.checks import VerifyResult
    from circuitgen.verify.faults import opened, write_mutant
    from circuitgen.verify.protection import fault_checks

    def checks(folder):
        board = read_build(folder)
        res = VerifyResult()
        fault_checks(board, simulate(board, only={"fault_open"}), res)
        return res

    out, syn = ref_build
    r = checks(out)
    vs = syn.design.board.supply_v
    for tag in ("g1", "g2", "gu"):
        c = r[f"protection.fault_{tag}_v"]
        assert c.status == "PASS" and vs - 1.0 < c.value < vs - 0.4, (tag, c.value)
    assert r["protection.fault_nominal_v"].status == "PASS"
    assert abs(r["protection.fault_nominal_v"].value) < 0.01
    sense = syn.circuit.by_role("fault.rsense_a").ref
    m = write_mutant(out, tmp_path / "cut", "sense resistor open", lambda k: opened(k, sense))
    rm = checks(m)
    for tag in ("g1", "g2", "gu"):
        assert rm[f"protection.fault_{tag}_v"].status == "FAIL"
        assert abs(rm[f"protection.fault_{tag}_v"].value) < 0.5
    assert rm["protection.fault_nominal_v"].status == "PASS"


def test_the_comparators_trip_level_lies_between_operation_and_the_swing(ref_build, tmp_path):
    """The open-gauge comparator's trip level at the first in-amp's output,
    by hand from the reference's parts: V_th = 5 V·34.8/(15 + 34.8) kΩ =
    3.4940 V behind R_th = 15‖34.8 = 10.48 kΩ, loaded by R_g + R_f = 1.01 MΩ:
    3.4940·1 MΩ/1.02048 MΩ = 3.4238 V at the comparator, × (20 + 10)/10 =
    10.271 V at the in-amp, between its operation (half the 13.8 V swing and
    the stroke's share) and the swing. R43 or R44 × 10 (the two divider
    faults verify passed, scripts/fault_campaign.py) bring it to ≈ 4.1 V and
    ≈ 2.8 V, below operation: protection.fault_trip_margin_v fails, from the
    values alone."""
    from circuitgen.io.readback import read_build
    from circuitgen.verify.checks import VerifyResult
    from circuitgen.verify.faults import scaled, write_mutant
    from circuitgen.verify.protection import fault_trip_check, fault_trip_levels
    out, syn = ref_build
    ckt = syn.circuit
    want = {"fault.rsense_a": 20e3, "fault.rsense_b": 10e3, "fault.rth_hi": 15e3,
            "fault.rth_lo": 34.8e3, "fault.rg": 10e3, "fault.rf": 1e6}
    assert {r: ckt.by_role(r).value for r in want} == want
    t = fault_trip_levels(read_build(out))
    assert t["nominal"] == pytest.approx(10.271, abs=2e-3)
    assert t["lo"] < t["nominal"] < t["hi"] and t["hi"] / t["lo"] - 1 < 0.05
    assert t["swing"] == pytest.approx(13.8)
    assert t["operation"] < t["lo"] and t["hi"] < t["swing"]
    res = VerifyResult()
    fault_trip_check(read_build(out), res)
    assert res["protection.fault_trip_margin_v"].status == "PASS"
    for role, hand in (("fault.rsense_b", 3.4238 * 1.2), ("fault.rth_hi", None)):
        ref = ckt.by_role(role).ref
        m = write_mutant(out, tmp_path / ref, f"{ref} x10", lambda k, r=ref: scaled(k, r, 10))
        tm = fault_trip_levels(read_build(m))
        if hand is not None:
            assert tm["nominal"] == pytest.approx(hand, rel=1e-3)
        assert tm["nominal"] < 0.6 * t["operation"]
        rm = VerifyResult()
        fault_trip_check(read_build(m), rm)
        assert rm["protection.fault_trip_margin_v"].status == "FAIL", role
