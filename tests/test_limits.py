"""Actuator and amplifier limits (issue 9, point 3): the bench HV amplifier's
voltage, current and slew limits against hand values, the [plant] range
keys, and the limits checks of verify on the reference design."""

import json

import numpy as np
import pytest

from circuitgen.cli import main
from circuitgen.model.design import Design, Plant
from circuitgen.sim.benches import plant_lines

#: with tests/test_verify.py and tests/test_faults.py, which read the same
#: verified build of the reference design (conftest.ref_verified)
XDIST_GROUP = "ref_verified"


def _tran(ngspice, design, drive_src, tstop, step="0.1u"):
    lines = ["* HV amplifier bench", f"VDRV DRIVE 0 {drive_src}"] + plant_lines(design) + [
        f".tran {step} {tstop} 0 {step} uic", ".end"]
    plots = ngspice.run("\n".join(lines))
    return next(v for n, v in plots if n.startswith("tran"))


def test_hv_amplifier_current_and_voltage_limits(ngspice):
    # 0 → 5 V at DRIVE (100 V out) in 1 ns into 330 nF: unlimited, the 21.9 Ω
    # output resistance would draw 100 V/21.9 Ω = 4.6 A; the 0.9 A limit
    # gives dV/dt = I/C = 0.9 A / 330 nF = 2.73 V/µs (150 V/µs · 330 nF =
    # 49.5 A of slew-limited current is not the lower limit here)
    d = Design(alpha=7700.0)
    v = _tran(ngspice, d, "PULSE(0 5 1u 1n 1n 1 2)", "80u")
    t, act = np.real(v["time"]), np.real(v["pact"])
    sel = (t > 5e-6) & (act < 80.0)
    rate = np.polyfit(t[sel], act[sel], 1)[0]
    assert rate == pytest.approx(0.9 / 330e-9, rel=0.03)
    # a DRIVE of 12 V asks 240 V: the output stops at +200 V
    v = _tran(ngspice, d, "PULSE(0 12 1u 1n 1n 1 2)", "200u")
    assert float(np.max(np.real(v["pact"]))) == pytest.approx(200.0, abs=0.5)


def test_hv_amplifier_slew_limit_below_the_current_limit(ngspice):
    # slew 1 V/µs into 330 nF is 0.33 A, below a 5 A current limit: the
    # slope is the slew rate
    d = Design(alpha=7700.0, plant=Plant(hv_current_limit_a=5.0, hv_slew_v_per_us=1.0))
    v = _tran(ngspice, d, "PULSE(0 5 1u 1n 1n 1 2)", "150u")
    t, act = np.real(v["time"]), np.real(v["pact"])
    sel = (t > 5e-6) & (act < 80.0)
    assert np.polyfit(t[sel], act[sel], 1)[0] == pytest.approx(1e6, rel=0.03)


@pytest.mark.parametrize("key,value,word", [
    ("hv_output_min_v", 5.0, "hv_output_min_v"),
    ("hv_output_max_v", 400.0, "hv_output_max_v"),
    ("hv_current_limit_a", 0.0, "hv_current_limit_a"),
    ("hv_slew_v_per_us", -1.0, "hv_slew_v_per_us")])
def test_bad_limits_are_one_line_exit_2(tmp_path, capsys, key, value, word):
    cfg = tmp_path / "d.toml"
    cfg.write_text(f"[plant]\n{key} = {value}\n")
    code = main(["build", "--alpha", "7700", "--config", str(cfg), "--out",
                 str(tmp_path / "b"), "--no-verify"])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2 and len(err) == 1 and word in err[0], err


def test_limits_checks_on_the_reference_design(ref_verified):
    """verify's limits checks on the reference design (conftest.ref_verified:
    built, then ``circuitgen verify``, exit 0)."""
    code, _, err, out = ref_verified
    assert code == 0, err
    rec = json.loads((out / "verify.json").read_text())
    ins = json.loads((out / "design.json").read_text())["inputs"]["plant"]
    assert (ins["hv_output_min_v"], ins["hv_output_max_v"]) == (-30.0, 200.0)
    checks = {c["id"]: c for c in rec["checks"]}
    # by hand: [-30, 200] V / 20 = [-1.5, 10] V; stroke 11.5 V × 0.72 µm/V = 8.28 µm,
    # shorter than 10 µm, so 80 % of it (6.62 µm) is the triangle about 4.25 V
    assert checks["limits.drive_range_v"]["status"] == "PASS"
    assert checks["limits.triangle_pp_m"]["value"] == pytest.approx(0.8 * 11.5 * 0.72e-6)
    assert checks["limits.full_step_final_error_pct"]["status"] == "PASS"
    fig = rec["figures"]["limits"]
    assert fig["drive_range_v"] == [-1.5, 10.0]
    assert fig["triangle_centre_v"] == pytest.approx(4.25)
    # the DRIVE clamp (issue 9 point 3), on the traces verify simulated: DRIVE
    # never leaves [-1.5, 10] V on the full-range step, the full-range
    # triangle and the recovery run (REF 25 % of the span beyond the top,
    # 12.875 V, from 2 ms, back to 4.25 V at 4 ms: max(2 ms, 8/α) held; then
    # as far below the bottom, -4.375 V, from 4 + max(5 ms, 16/α) = 9 ms,
    # back at 11 ms)
    from circuitgen.sim.results import Results
    sim = Results.load(out / "results.npz")
    for deck in ("full_step", "triangle_full", "recovery"):
        drv = sim.traces[deck]["drive"]
        assert -1.5 < drv.min() and drv.max() < 10.0, (deck, drv.min(), drv.max())
    rec = sim.traces["recovery"]
    t, drv, d = rec.t, rec["drive"], rec["d"]
    assert rec["ref"][np.searchsorted(t, 3e-3)] == pytest.approx(10 + 0.25 * 11.5, abs=1e-6)
    # held: the upper clamp, above the triangle's top and inside 10 V
    held = drv[(t > 3.5e-3) & (t < 4e-3)]
    assert 9.0 < held.min() and held.max() < 10.0
    # no windup: within 2 % of the stroke (0.166 µm) of 4.25 V × 0.72 µm/V
    # from 2 ms after REF returns (the linear loop's own settling is 1.3 ms
    # for the full-range step; a wound-up integrator would first unwind)
    assert rec["ref"][np.searchsorted(t, 10e-3)] == pytest.approx(-1.5 - 0.25 * 11.5, abs=1e-6)
    held = drv[(t > 10.5e-3) & (t < 11e-3)]
    assert -1.5 < held.min() and held.max() < -1.0
    late = ((t > 4e-3 + 2e-3) & (t < 9e-3)) | (t > 11e-3 + 2e-3)
    assert np.max(np.abs(d[late] - 4.25 * 0.72e-6)) < 0.02 * 8.28e-6
    assert checks["limits.full_step_drive_peak_v"]["status"] == "PASS"
    assert checks["limits.recovery_s"]["status"] == "PASS"


@pytest.mark.slow
@pytest.mark.ngspice
def test_a_slow_loops_long_recovery_run_takes_longer_steps_and_the_same_figures(tmp_path):
    """α = 50: the recovery run lasts 0.97 s and takes steps of at most
    t_end/LONG_RUN_STEPS = 24 µs rather than 10 µs (the reference's runs,
    17 ms at most, keep 10 µs): against the same run in 10 µs steps, the
    recovery time within 0.5 % and the clamp's hold error within 10 % (5 µs
    against 10 µs moved it by 20 % on α = 7700 and 30000)."""
    import circuitgen.sim.verification_decks as vd
    from circuitgen.build import build
    from circuitgen.io.readback import read_build
    from circuitgen.sim.simulate import simulate
    from circuitgen.verify import check_results
    from conftest import without_kicad_project
    with without_kicad_project():
        build(Design(alpha=50.0, fc_hz=10.0), tmp_path / "a50", schematics=False)
    board = read_build(tmp_path / "a50")
    decks = {dk.name: dk for dk in vd.build_decks(board)[0]}
    t_end = float(decks["recovery"].analyses[0].split()[2])
    assert t_end > 0.9 and vd.long_run_step_s(t_end) == pytest.approx(t_end / 40000)
    assert decks["recovery"].analyses[0].split()[1] == f"{t_end / 40000:g}"
    only = {"step", "triangle_closed", "triangle_full", "full_step", "recovery"}
    got = {}
    for steps in (vd.LONG_RUN_STEPS, 10 ** 9):          # 10**9: every run at 10 µs
        vd.LONG_RUN_STEPS, keep = steps, vd.LONG_RUN_STEPS
        try:
            res = check_results(board, simulate(board, only=only))
        finally:
            vd.LONG_RUN_STEPS = keep
        got[steps] = {c.id: c.value for c in res.checks}
    ours, fine = got[vd.LONG_RUN_STEPS], got[10 ** 9]
    assert ours["limits.recovery_s"] == pytest.approx(fine["limits.recovery_s"], rel=5e-3)
    assert ours["limits.clamp_hold_error_v"] == pytest.approx(fine["limits.clamp_hold_error_v"],
                                                              rel=0.1)
