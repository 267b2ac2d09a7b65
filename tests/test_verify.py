"""circuitgen verify on real builds: the paper's design and two others pass
every check; verify.json carries every figure with its tolerance; bad
folders and failing simulations give one-line errors."""

import io
import json

import pytest

from circuitgen.build import build
from circuitgen.cli import main
from circuitgen.design import Design


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


_DONE = {}


def _verified(tmp_path_factory, alpha, fc):
    """build (which ends with verify) once per design."""
    if (alpha, fc) not in _DONE:
        out = tmp_path_factory.mktemp("v") / "build"
        code, stdout, err = _run(["build", "--alpha", str(alpha), "--fc", str(fc),
                                  "--out", str(out)])
        _DONE[alpha, fc] = (code, stdout, err, out, alpha, fc)
    return _DONE[alpha, fc]


@pytest.fixture(scope="module", params=[(7700.0, 10.0), (3000.0, 2.0), (12000.0, 30.0),
                                        (2000.0, 0.6), (15000.0, 200.0)],
                ids=["paper-7700-10", "3000-2", "12000-30", "edge-fc-0.6", "edge-fc-200"])
def verified(request, tmp_path_factory, ngspice):
    return _verified(tmp_path_factory, *request.param)


@pytest.fixture(scope="module")
def paper_verified(tmp_path_factory, ngspice):
    return _verified(tmp_path_factory, 7700.0, 10.0)


def test_every_check_passes(verified):
    code, stdout, err, out, *_ = verified
    rec = json.loads((out / "verify.json").read_text())
    failed = [c["name"] for c in rec["checks"] if c["status"] == "FAIL"]
    assert code == 0 and not failed, failed
    assert "[1/4]" in err and "[4/4]" in err          # progress on the terminal
    assert "PASS" in stdout


def test_verify_json_states_every_tolerance(verified):
    *_, out, alpha, fc = verified
    rec = json.loads((out / "verify.json").read_text())
    for c in rec["checks"]:
        assert {"value", "limit", "unit", "status", "why", "kind"} <= set(c)
        if c["kind"] != "info":
            assert c["why"], c["name"]
    groups = {c["group"] for c in rec["checks"]}
    assert {"AC stages", "closed loop", "transient", "noise"} <= groups
    f = rec["figures"]
    # the measured crossover is the requested one (hand: within 1 %)
    assert abs(f["fc_measured_hz"] / fc - 1) < 0.01
    assert rec["timing"]["ngspice_s"] <= rec["timing"]["total_s"]


def test_paper_design_reproduces_paper_scale(paper_verified):
    *_, out, alpha, fc = paper_verified
    f = json.loads((out / "verify.json").read_text())["figures"]
    cl = f["closed_loop"]["ngspice"]
    assert abs(cl["resonance_hz"] / 2400 - 1) < 0.02
    assert 1500 < cl["bandwidth_hz"] < 2100
    n = f["closed_loop_noise"]
    # Eq. 29 with the paper's 20 pm/√Hz is 0.112 nm: hand value
    assert abs(n["formula_with_paper_20pm_m"] / 0.112e-9 - 1) < 0.01
    assert 0.1e-9 < n["six_sigma_pp_m"] < 1.0e-9


def test_design_file_stage_with_e24_passes(tmp_path, ngspice):
    """Another stage from a design file (3 kHz resonance, f_c 5 Hz, E24/E6):
    verify compares ngspice with the ideal model of the board as built, so
    the coarse series moves α and f_c but no check."""
    cfg = tmp_path / "stage.toml"
    cfg.write_text("fc_hz = 5.0\n[plant]\nresonance_hz = 3000.0\nzero_hz = 1500.0\n"
                   "[board]\nresistor_series = 'E24'\ncapacitor_series = 'E6'\n")
    out = tmp_path / "b"
    code, stdout, err = _run(["build", "--alpha", "6000", "--config", str(cfg), "--no-report",
                              "--out", str(out)])
    rec = json.loads((out / "verify.json").read_text())
    failed = [c["name"] for c in rec["checks"] if c["status"] == "FAIL"]
    assert code == 0 and not failed, failed
    cl = rec["figures"]["closed_loop"]["ngspice"]
    assert abs(cl["resonance_hz"] / 3000 - 1) < 0.02       # the stage's own resonance


def test_verify_needs_a_design(tmp_path):
    code, _, err = _run(["verify", str(tmp_path)])
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "design.json" in lines[0]
    assert not (tmp_path / "verify.json").exists()


def test_verify_refuses_netlists_that_do_not_match(tmp_path):
    out = tmp_path / "b"
    build(Design(alpha=7700.0, fc_hz=10.0), out)
    (out / "verify.json").write_text("{}")
    ch = out / "channel.cir"
    ch.write_text(ch.read_text().replace("59k", "60k"))
    code, _, err = _run(["verify", str(out)])
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "channel.cir" in lines[0] and "does not match" in lines[0]
    assert (out / "verify.json").read_text() == "{}"


def test_failing_simulation_is_one_line_and_writes_nothing(tmp_path, ngspice, monkeypatch):
    """A deck ngspice rejects (a resistor without a value) stops verify with
    one line naming ngspice, and verify.json is left as it was."""
    out = tmp_path / "b"
    build(Design(alpha=7700.0, fc_hz=10.0), out)
    from circuitgen import verify as vmod
    real = vmod.channel_bench
    monkeypatch.setattr(vmod, "channel_bench",
                        lambda *a, **k: real(*a, **k).replace(".end\n", "RBROKEN 1 2\n.end\n"))
    code, _, err = _run(["verify", str(out)])
    assert code == 3
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(("[", " "))]
    assert len(lines) == 1 and "ngspice" in lines[0], err
    assert not (out / "verify.json").exists()


def test_triangle_deviation_hand_values():
    """A perfect triangle deviates by nothing; a 2.4 kHz ripple of amplitude
    A on it deviates by ≈ 2A p-p and A/√2 RMS (the best-fit line removes
    little of a ripple with nine cycles in the window)."""
    import math
    import numpy as np
    from circuitgen.verify import _deviation, _tri
    per = 1 / 130.0
    t = np.linspace(0, 4 * per, 40001)
    tri = _tri(t, 3e-7, 130.0)
    pp, rms = _deviation(t, tri, per)
    assert pp < 1e-15 and rms < 1e-15
    a = 1e-8
    pp, rms = _deviation(t, tri + a * np.sin(2 * np.pi * 2400 * t), per)
    assert 1.9 * a < pp < 2.2 * a       # the fitted line tilts a little with the ripple
    assert abs(rms / (a / math.sqrt(2)) - 1) < 0.05
