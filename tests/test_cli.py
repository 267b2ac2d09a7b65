"""circuitgen build from the command line: outputs, messages, bad input."""

import csv
import io
import json
import math

import pytest

from circuitgen.cli import main
from circuitgen.series import SERIES


def run(argv):
    if argv and argv[0] == "build" and "--verify" not in argv:
        argv = argv + ["--no-verify"]          # verify has its own tests
    argv = [a for a in argv if a != "--verify"]
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def test_build_writes_every_file(tmp_path):
    out = tmp_path / "b"
    code, stdout, err = run(["build", "--alpha", "7700", "--fc", "10", "--out", str(out)])
    assert code == 0, err
    names = {"board.cir", "channel.cir", "models.lib", "design.json", "bom.csv"}
    assert names <= {p.name for p in out.iterdir()}
    assert "alpha" in stdout and "1/s" in stdout and "Hz" in stdout


def test_design_json_components_orderable(tmp_path):
    out = tmp_path / "b"
    assert run(["build", "--alpha", "7700", "--fc", "10", "--out", str(out)])[0] == 0
    rec = json.loads((out / "design.json").read_text())
    comps = rec["components"]
    assert comps and all({"ref", "value", "stage"} <= set(c) for c in comps)
    passives = [c for c in comps if c["kind"] != "U"]
    assert {c["series"] for c in passives} == {"E96", "E12", "bridge completion"}
    for c in passives:
        assert {"series", "tolerance"} <= set(c)
        if c["series"] == "bridge completion":       # equal to the gauges, not a series value
            assert c["value_si"] == 350.0, c
        else:
            assert _in_series(c["value_si"], c["series"]), c
    r = rec["realized"]
    assert abs(r["alpha"]["realized"] / 7700 - 1) < 0.01
    assert abs(r["fc"]["realized"] / 10 - 1) < 0.01
    # realized α and fc recomputed by hand from the component values
    by_role = {c["role"]: c for c in comps}
    alpha = 1 / (by_role["int.r"]["value_si"] * by_role["int.c"]["value_si"])
    fc = 1 / (2 * math.pi * by_role["filter.r"]["value_si"] * by_role["filter.c"]["value_si"])
    assert math.isclose(alpha, r["alpha"]["realized"], rel_tol=1e-9)
    assert math.isclose(fc, r["fc"]["realized"], rel_tol=1e-9)


def _in_series(value, series):
    mant = value / 10 ** math.floor(math.log10(value) + 1e-9)
    return any(abs(mant - m) < 1e-6 for m in SERIES[series])


def _alpha_fc_by_hand(rec):
    """α = 1/(R C) of the integrator, fc = 1/(2π R C) of the filter, from
    the component values in design.json."""
    v = {c["role"]: c["value_si"] for c in rec["components"] if c["kind"] != "U"}
    return 1 / (v["int.r"] * v["int.c"]), 1 / (2 * math.pi * v["filter.r"] * v["filter.c"])


def test_bom_counts_match_design(tmp_path):
    out = tmp_path / "b"
    run(["build", "--alpha", "7700", "--fc", "10", "--out", str(out)])
    rows = list(csv.DictReader(io.StringIO((out / "bom.csv").read_text(encoding="utf-8"))))
    n = json.loads((out / "design.json").read_text())["components"]
    assert sum(int(r["quantity per channel"]) for r in rows) == len(n)
    assert sum(int(r["quantity (board, 2 channels)"]) for r in rows) == 2 * len(n)
    refs = " ".join(r["references (per channel)"] for r in rows).split()
    assert sorted(refs) == sorted(c["ref"] for c in n)


@pytest.mark.parametrize("series", ["E24", "E96"])
@pytest.mark.parametrize("alpha,fc", [(3000, 2), (12000, 30), (7700, 10)])
def test_alpha_fc_within_1pct_e96(tmp_path, series, alpha, fc):
    out = tmp_path / "b"
    code, _, err = run(["build", "--alpha", str(alpha), "--fc", str(fc), "--series", series,
                        "--out", str(out)])
    assert code == 0, err
    rec = json.loads((out / "design.json").read_text())
    limit = 0.01 if series == "E96" else 0.03
    a, f = _alpha_fc_by_hand(rec)
    assert abs(a / alpha - 1) < limit and abs(f / fc - 1) < limit
    # the error design.json reports is the one of the values it lists
    r = rec["realized"]
    assert r["alpha"]["error_pct"] == pytest.approx(100 * (a / alpha - 1), abs=1e-3)
    assert r["fc"]["error_pct"] == pytest.approx(100 * (f / fc - 1), abs=1e-3)
    for c in rec["components"]:
        if c["kind"] == "R" and c["series"] != "bridge completion":
            assert c["series"] == series and _in_series(c["value_si"], series), c


def test_alpha_omitted_uses_root_locus_optimum(tmp_path):
    out = tmp_path / "b"
    code, stdout, _ = run(["build", "--fc", "10", "--out", str(out)])
    assert code == 0
    assert "optimal" in stdout
    rec = json.loads((out / "design.json").read_text())
    from circuitgen import ideal
    from circuitgen.design import Design
    a = rec["realized"]["alpha"]["requested"]
    d = Design(fc_hz=10.0)
    # the chosen α damps at least as well as its neighbours ±10 %
    z = ideal.min_damping(d, a)
    assert z >= ideal.min_damping(d, a * 1.1) and z >= ideal.min_damping(d, a / 1.1)


BAD = [
    (["--alpha", "0"], "alpha"),
    (["--alpha", "-5"], "alpha"),
    (["--alpha", "abc"], "alpha"),
    (["--alpha", "nan"], "alpha"),
    (["--alpha", "1e-3"], "alpha"),
    (["--alpha", "1e9"], "alpha"),
    (["--fc", "0"], "fc"),
    (["--fc", "-1"], "fc"),
    (["--fc", "0.2"], "fc"),
    (["--fc", "500"], "fc"),
    (["--series", "E48"], "series"),
    (["--cap-series", "E3"], "cap-series"),
    (["--supply", "30"], "supply"),
]


@pytest.mark.parametrize("extra,name", BAD)
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, extra, name):
    out = tmp_path / "b"
    argv = ["build", "--out", str(out)] + (["--alpha", "7700"] if "--alpha" not in extra else []) + extra
    code, stdout, err = run(argv) if "abc" not in extra and "nan" not in extra else _sysexit(argv)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and name in lines[0], err
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def _sysexit(argv):
    import contextlib
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as e:
        main(argv)
    return e.value.code, "", err.getvalue()


def test_bad_input_keeps_existing_dir_untouched(tmp_path):
    out = tmp_path / "b"
    assert run(["build", "--alpha", "7700", "--fc", "10", "--out", str(out)])[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    code, _, err = run(["build", "--alpha", "7700", "--fc", "0", "--out", str(out)])
    assert code == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("text,word", [
    ("[plant\nresonance_hz = 1", "TOML"),
    ("[plant]\nresonance_hz = 'fast'\n", "plant.resonance_hz"),
    ("[plant]\nwobble = 3\n", "plant.wobble"),
    ("[stage]\nx = 1\n", "stage"),
    ("[parts]\nforce_buffer = 'LM741'\n", "force_buffer"),
    ("[plant]\nzero_hz = 3000.0\n", "plant.zero_hz"),
    ("[force]\ncapacitance_f = -3e-9\n", "force.capacitance_f"),
])
def test_bad_design_file(tmp_path, text, word):
    cfg = tmp_path / "d.toml"
    cfg.write_text(text)
    out = tmp_path / "b"
    code, _, err = run(["build", "--alpha", "7700", "--config", str(cfg), "--out", str(out)])
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and word in lines[0], err
    assert not out.exists()


def test_design_file_overrides(tmp_path):
    cfg = tmp_path / "d.toml"
    cfg.write_text("fc_hz = 20.0\n[board]\nresistor_series = 'E24'\n")
    out = tmp_path / "b"
    assert run(["build", "--alpha", "7700", "--config", str(cfg), "--out", str(out)])[0] == 0
    rec = json.loads((out / "design.json").read_text())
    assert rec["inputs"]["fc_hz"] == 20.0
    assert abs(_alpha_fc_by_hand(rec)[1] / 20.0 - 1) < 0.03
    resistors = [c for c in rec["components"] if c["kind"] == "R"]
    assert {c["series"] for c in resistors} == {"E24", "bridge completion"}
    assert all(_in_series(c["value_si"], "E24") for c in resistors if c["series"] == "E24")


def test_missing_simulator_message(monkeypatch):
    from circuitgen import spice
    from circuitgen.errors import SimulatorMissing
    monkeypatch.setenv("NGSPICE_LIBRARY_PATH", "/nonexistent/libngspice.so")
    monkeypatch.setattr(spice, "_CANDIDATES", ())
    monkeypatch.setattr(spice.ctypes.util, "find_library", lambda name: None)
    with pytest.raises(SimulatorMissing) as e:
        spice.find_library()
    assert "apt-get install ngspice libngspice0" in str(e.value)
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(SimulatorMissing) as e:
        spice.find_executable()
    assert "apt-get install" in str(e.value)


def test_build_without_ngspice_says_how_to_install_and_writes_nothing(tmp_path, monkeypatch):
    from circuitgen import spice
    monkeypatch.setenv("NGSPICE_LIBRARY_PATH", "/nonexistent/libngspice.so")
    monkeypatch.setattr(spice, "_CANDIDATES", ())
    monkeypatch.setattr(spice.ctypes.util, "find_library", lambda name: None)
    out = tmp_path / "b"
    code, _, err = run(["build", "--alpha", "7700", "--fc", "10", "--out", str(out), "--verify"])
    assert code == 3
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "apt-get install ngspice libngspice0" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("verify_status,report_status,want", [(0, 0, 0), (0, 4, 4), (1, 4, 1),
                                                              (1, 0, 1)])
def test_build_exit_status_of_verify_and_report(tmp_path, monkeypatch, verify_status,
                                                report_status, want):
    """build = netlists, verify, report: a failed check (1) outranks a failed
    report section (4), which outranks success. verify and report stand in
    here by their exit statuses; their own tests run them."""
    from circuitgen import cli, spice
    monkeypatch.setattr(spice, "find_library", lambda: "libngspice.so")
    monkeypatch.setattr(spice, "find_executable", lambda: "ngspice")
    monkeypatch.setattr(cli, "_verify", lambda out, so, se: cli.ExitStatus(verify_status))
    monkeypatch.setattr(cli, "_report", lambda out, so, se: cli.ExitStatus(report_status))
    out = tmp_path / "b"
    code = main(["build", "--alpha", "7700", "--fc", "10", "--out", str(out)],
                stdout=io.StringIO(), stderr=io.StringIO())
    assert code == want
    assert (out / "channel.cir").exists()
