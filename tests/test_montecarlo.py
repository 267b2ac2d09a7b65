"""circuitgen montecarlo on the reference design (α = 7700, f_c = 10 Hz):
the drawn values follow the stated distribution (σ of α predicted by hand
from the integrator's R and C and the difference amplifier's resistors),
each run's α and f_c are its own values' 1/(RC), a run's figures equal a
full verify of that run's netlist, the worst-case corner of α is the one
derived by hand, the same seed gives the same record in one process, two
processes and a Dask cluster (a scheduler and a worker started here as
separate processes), and bad input is one line and exit 2."""

import io
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from circuitgen.cli import main
from circuitgen.montecarlo.sampling import SIGMA_TRUNCATED, draw_runs
from circuitgen.model.passives import TCR
from conftest import without_kicad_project

RUNS, SEED = 8, 11           # one batch (TAIL_BATCH_SIZE 8): one ngspice process
#: runs of the Dask cluster's record, compared with the first runs of the
#: local one (run i is drawn from SeedSequence(seed).spawn(runs)[i], the
#: same for any number of runs)
DASK_RUNS = 2
#: runs of the two-process record (one batch)
W2_RUNS = 4


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from circuitgen.build import build
    from circuitgen.model.design import Design
    out = tmp_path_factory.mktemp("mc") / "build"
    with without_kicad_project():            # (nothing here reads kicad/)
        build(Design(alpha=7700.0, fc_hz=10.0), out, schematics=False)
    return out


@pytest.fixture(scope="module")
def ref(built):
    """{role: reference} of the parts the hand formulas below use: the
    difference amplifier's four resistors (k_pos), the integrator's R and C,
    DRIVE's isolation resistor, the filter's R and C, the bridge's two
    completion resistors."""
    from circuitgen.io.readback import read_build
    ckt = read_build(built).circuit
    return {role: ckt.by_role(role).ref
            for role in ("err.r1", "err.r2", "err.r3", "err.r4", "int.r", "int.c", "drive.riso",
                         "filter.r", "filter.c", "bridge.dummy1", "bridge.dummy2")}


def _copy(built, tmp_path, name):
    dst = tmp_path / name
    dst.mkdir()
    for f in ("design.json", "channel.cir", "models.lib"):
        shutil.copy(built / f, dst / f)
    return dst


@pytest.fixture(scope="module")
def one_worker_run(built, ngspice):
    """``circuitgen montecarlo`` in this process, RUNS runs of SEED, asking a
    yield of at least 0.5: (exit status, the record, stdout, stderr)."""
    code, out, err = _run(["montecarlo", str(built), "--runs", str(RUNS), "--seed", str(SEED),
                           "--no-worst-case", "--min-yield", "0.5"])
    assert code in (0, 1), err              # (1: the yield, test_min_yield_not_met_is_exit_1)
    return code, json.loads((built / "montecarlo.json").read_text()), out, err


@pytest.fixture(scope="module")
def one_worker(one_worker_run):
    """(the record, stdout) of the module's run."""
    _code, rec, out, _err = one_worker_run
    return rec, out


def _k_pos(r1, r2, r3, r4):
    return r4 / (r3 + r4) * (1 + r2 / r1)


def _k_pos_of(v, ref):
    """k_pos of the values ``v`` {ref: value}."""
    return _k_pos(*(v[ref[f"err.r{i}"]] for i in (1, 2, 3, 4)))


def _iso(r_iso, r_in=10e3):
    """DRIVE's isolation resistor into the HV amplifier's 10 kΩ input."""
    return r_in / (r_in + r_iso)


def test_every_run_figure_is_in_the_vocabulary(one_worker):
    """A run's figures are montecarlo.json's, each the figures' vocabulary's
    montecarlo.<key> with its unit."""
    from circuitgen.model.figures import FIGURES
    rec, _ = one_worker
    keys = {k.removeprefix("montecarlo.") for k in FIGURES if k.startswith("montecarlo.")}
    for r in rec["runs"]:
        assert set(r["figures"]) == keys
    assert rec["units"] == {k: FIGURES[f"montecarlo.{k}"].unit for k in keys}
    assert rec["units"]["bandwidth_hz"] == "Hz" and rec["units"]["tracking_pp_m"] == "m"


def test_alpha_and_fc_are_each_runs_own_values(one_worker, built, ref):
    rec, out = one_worker
    assert rec["seed"] == SEED and len(rec["runs"]) == RUNS
    assert [r["index"] for r in rec["runs"]] == list(range(RUNS))
    for r in rec["runs"]:
        v = r["values"]
        alpha = (_k_pos_of(v, ref) * _iso(v[ref["drive.riso"]])
                 / (v[ref["int.r"]] * v[ref["int.c"]]))
        assert r["figures"]["alpha"] == pytest.approx(alpha, rel=1e-12)
        assert r["figures"]["fc_hz"] == pytest.approx(
            1 / (2 * math.pi * v[ref["filter.r"]] * v[ref["filter.c"]]), rel=1e-12)
        assert 288.15 <= r["temperature_k"] <= 308.15
    # the values differ from run to run, and the CSV holds the same runs
    assert len({r["values"][ref["int.r"]] for r in rec["runs"]}) == RUNS
    rows = (built / "montecarlo.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert len(rows) == RUNS + 1
    assert float(rows[4].split(",")[head.index("alpha")]) == rec["runs"][3]["figures"]["alpha"]
    # no [spec] key in this design: the paper's figures are INFO, said so
    assert "no [spec] key set" in rec["criteria_source"] and "no [spec] key set" in out
    assert rec["yield"] == sum(r["passed"] for r in rec["runs"]) / RUNS


def test_alpha_spread_is_the_stated_distribution(built, ref):
    """σ of α = k_pos/(R C) by hand: each part's σ is tolerance/3 times the
    truncated normal's 0.98658; the four 0.1 % resistors of k_pos add σ_m²
    (∂ln k_pos = (δr4 − δr3 + δr2 − δr1)/2); the TCRs (uniform ±b) times a
    uniform ±10 K add (b/√3·10/√3)² each. 4000 draws: the sample σ within
    5 % (its standard error is ≈ 1/√(2N) = 1.1 %); a uniform distribution
    of the tolerance would be 73 % off."""
    from circuitgen.io.readback import read_build
    from circuitgen.model.circuit import Circuit
    ckt = read_build(built).circuit
    n = 4000
    # the parts of α and f_c only (each part's draw is its own: the others
    # would only cost time)
    mine = Circuit(ckt.name, ckt.ports, [ckt[r] for r in ref.values()])
    draws = draw_runs(mine, n, 123)
    a = np.array([_k_pos_of(d.values, ref) / (d.values[ref["int.r"]] * d.values[ref["int.c"]])
                  for d in draws])
    fc = np.array([1 / (2 * math.pi * d.values[ref["filter.r"]] * d.values[ref["filter.c"]])
                   for d in draws])
    tr, tc, tm = 0.01, 0.05, 0.001
    temp = lambda b: (b / math.sqrt(3) * 10 / math.sqrt(3)) ** 2   # noqa: E731
    s_r = (tr / 3 * SIGMA_TRUNCATED) ** 2 + temp(TCR["thin_film_1pct"][0])
    s_c = (tc / 3 * SIGMA_TRUNCATED) ** 2 + temp(TCR["c0g"][0])
    s_m = (tm / 3 * SIGMA_TRUNCATED) ** 2 + temp(TCR["thin_film_0p1pct"][0])
    predicted_alpha = math.sqrt(s_r + s_c + s_m)
    predicted_fc = math.sqrt(s_r + s_c)
    assert np.std(np.log(a), ddof=1) == pytest.approx(predicted_alpha, rel=0.05)
    assert np.std(np.log(fc), ddof=1) == pytest.approx(predicted_fc, rel=0.05)
    assert SIGMA_TRUNCATED == pytest.approx(0.98658, abs=1e-5)
    # no value of any part beyond its tolerance plus its temperature drift
    for d in draw_runs(ckt, 200, 123):
        assert len(d.values) > 60
        for c in ckt.components:
            if c.ref in d.values:
                assert abs(d.values[c.ref] / c.value - 1) <= c.tolerance + 35e-6 * 10 + 1e-12


def test_untrimmed_offset_is_the_bridge_imbalance(one_worker, ref):
    """The operating point's displacement (ngspice .op of each run's loop)
    against the bridge by hand: the loop moves the stage until the gauges
    cancel the completion resistors' imbalance, d = −ΔV/S_b with
    ΔV = V_b·(R_g/(R2 + R_g) − R3/(R_g + R3)) and S_b = S_s/A_v; the
    gauges' δ·V product leaves ≈ k·d (≈ 1e-4 here) and ngspice's tolerance
    ≈ 10 nm."""
    rec, _ = one_worker
    v_b, r_g, s_b = 5.0, 350.0, 0.3633e6 / 2000
    # beyond the stroke the loop runs the integrator to its rail (±14.9 V, no
    # clamp on the board) and the bench HV amplifier stops at −30 V or +200 V
    # (+0.1 % of the excess: benches.HV_CLIP_LEAK): d = 0.72 µm/V / 20 × V_out
    d_floor = 0.72e-6 / 20 * (-30 + 1e-3 * (20 * -14.9 + 30))
    d_ceil = 0.72e-6 / 20 * (200 + 1e-3 * (20 * 14.9 - 200))
    for r in rec["runs"]:
        v = r["values"]
        r_a, r_b = v[ref["bridge.dummy1"]], v[ref["bridge.dummy2"]]   # SGEXC–SGP, SGN–0
        d = -v_b * (r_g / (r_a + r_g) - r_b / (r_g + r_b)) / s_b
        assert r["figures"]["dc_displacement_m"] == pytest.approx(
            min(max(d, d_floor), d_ceil), rel=1e-3, abs=2e-8)
    # foil dummies at ±0.01 % (3σ): |d| up to V_b·2e-4/4/S_b = 2.75 µm, σ ≈ 0.32 µm
    assert max(abs(r["figures"]["dc_displacement_m"]) for r in rec["runs"]) > 3e-7


def test_mc_spread_of_alpha_fits_the_prediction(one_worker):
    """The runs' σ of ln α against the prediction: χ² bounds at 99.9 %."""
    from scipy.stats import chi2
    rec, _ = one_worker
    a = np.log([r["figures"]["alpha"] for r in rec["runs"]])
    pred2 = (0.01 / 3 * SIGMA_TRUNCATED) ** 2 + (0.05 / 3 * SIGMA_TRUNCATED) ** 2
    stat = (RUNS - 1) * np.var(a, ddof=1) / pred2
    assert chi2.ppf(0.0005, RUNS - 1) < stat < chi2.ppf(0.9995, RUNS - 1)
    st = rec["statistics"]["alpha"]
    assert st["mean"] == pytest.approx(np.mean(np.exp(a)), rel=1e-12)
    assert st["q0.001"] <= st["mean"] <= st["q0.999"]


@pytest.mark.slow
def test_a_run_equals_a_full_verify_of_its_netlist(one_worker, built, tmp_path):
    """Run 7's values written as channel.cir (subckt_text of with_values)
    into a copy of the folder and verified from scratch."""
    from circuitgen.io.spice import CHANNEL, subckt_text
    from circuitgen.io.readback import read_build
    from circuitgen.verify import verify
    rec, _ = one_worker
    run = rec["runs"][7]
    board = read_build(built)
    dst = _copy(built, tmp_path, "run7")
    (dst / "channel.cir").write_text(subckt_text(board.circuit.with_values(run["values"]),
                                                 CHANNEL, ["* Monte Carlo run 7"]))
    res = verify(dst)
    fig = run["figures"]
    back = read_build(dst).realized
    for k, rk in (("alpha", "alpha"), ("fc_hz", "fc"), ("g_h", "g_h"), ("g_l", "g_l")):
        assert fig[k] == pytest.approx(back[rk]["realized"], rel=1e-11)
    # ngspice: the same deck lines, but verify's .op lands elsewhere: the
    # stage at d ≈ 0 with the g_L stage's output at the bridge offset, where
    # the batch's (Newton from the nominal point) has moved the stage to null
    # it; the gauges' δ·V makes the small-signal gain depend on d by k·d
    d = board.design
    k_per_m = 2 * d.strain.sensitivity_v_per_m / d.strain.amp_gain / d.strain.excitation_v
    op_dep = 2 * k_per_m * abs(fig["dc_displacement_m"])
    assert op_dep < 1e-3
    cl = res.figures["closed_loop"]["ngspice"]
    assert fig["bandwidth_hz"] == pytest.approx(cl["bandwidth_hz"], rel=1e-5 + op_dep)
    assert fig["damping_db"] == pytest.approx(cl["damping_db"], abs=1e-4 + 20 * op_dep)
    assert fig["damping_ratio"] == pytest.approx(res.figures["damping_ratio"]["ngspice_fit"],
                                                 abs=1e-5 + op_dep)
    nz = res.figures["closed_loop_noise"]
    assert fig["noise_6sigma_m"] == pytest.approx(6 * nz["python_control_sigma_m"], rel=1e-6)
    assert fig["noise_6sigma_m"] == pytest.approx(6 * nz["sigma_m"], rel=0.05)   # .noise
    tri = res.figures["triangle_130hz_600nm"]["closed"]
    assert fig["tracking_pp_m"] == pytest.approx(tri["python_control_pp_m"], rel=1e-6)
    # (verify's ngspice transients start from rest and carry the untrimmed
    # bridge offset's settling: no figure of theirs to compare a step with)
    # the step's 2 % settling: python-control's own step response
    import control
    from circuitgen.model import ideal
    gcl, _ = ideal.closed_loop(d, back["alpha"]["realized"], g_l=back["g_l"]["realized"],
                               g_h=back["g_h"]["realized"], fc_hz=back["fc"]["realized"])
    ts = np.arange(0.0, 19e-3, 5e-6)
    y = control.step_response(gcl, ts).outputs / d.plant.dc_gain_m_per_v
    assert fig["step_settling_s"] == pytest.approx(ts[np.where(np.abs(y - 1) > 0.02)[0][-1]],
                                                   abs=1e-9)
    poles = next(c for c in res.checks if c.id == "loop.max_pole_real")
    assert fig["max_pole_real"] == pytest.approx(poles.value, rel=1e-6)
    assert fig["strain_noise_m_per_rthz"] == pytest.approx(
        res.figures["strain_noise"]["white_m_per_rthz"], rel=0.05)
    # from the values (ideal amplifiers) vs ngspice's: the in-amp's loop gain
    mm = res.figures["path_sensitivity_v_per_m"]["mismatch_pct"] / 100
    assert fig["path_mismatch"] == pytest.approx(mm, abs=3e-3)


@pytest.mark.slow
def test_three_runs_agree_with_a_full_verify_within_half_a_percent(one_worker, built,
                                                                      tmp_path):
    """The runs of the module with the smallest, the median and the largest
    ζ, each written as channel.cir and verified from scratch: bandwidth,
    damping and ζ within 0.5 % of verify's (issue 18)."""
    from circuitgen.io.spice import CHANNEL, subckt_text
    from circuitgen.io.readback import read_build
    from circuitgen.verify import verify
    rec, _ = one_worker
    runs = sorted(rec["runs"], key=lambda r: r["figures"]["damping_ratio"])
    board = read_build(built)
    for run in (runs[0], runs[len(runs) // 2], runs[-1]):
        dst = _copy(built, tmp_path, f"run{run['index']}")
        (dst / "channel.cir").write_text(subckt_text(board.circuit.with_values(run["values"]),
                                                     CHANNEL, [f"* run {run['index']}"]))
        res = verify(dst)
        cl = res.figures["closed_loop"]["ngspice"]
        fig = run["figures"]
        assert fig["bandwidth_hz"] == pytest.approx(cl["bandwidth_hz"], rel=5e-3)
        assert fig["damping_db"] == pytest.approx(cl["damping_db"], rel=5e-3)
        assert fig["damping_ratio"] == pytest.approx(res.figures["damping_ratio"]["ngspice_fit"],
                                                     rel=5e-3)


@pytest.mark.slow
def test_a_thousand_runs_lie_where_their_parts_put_them(built, tmp_path):
    """1000 runs of seed 2 with two workers (issue 18: runs 95 and 484 of
    seed 1 once read ζ 1.21/1.51 where 0.1-1 % parts cannot move it by
    0.8). Each run's ngspice ζ lies within 0.01 of the least-damped pair of
    its own model as built (python-control's poles of the run's α, f_c, g_L,
    g_H: an independent path; verify allows 0.02), so the runs' spread of ζ
    is the parts' own; damping and bandwidth stay within 3 % and 2 % of the
    median (measured 1.23 % and 0.64 %; ζ 4.51 %, its model 4.49 %). A run
    without figures is held by a DRIVE clamp and says so (measured: 5)."""
    import control
    from circuitgen.io.readback import read_build
    from circuitgen.model import ideal
    from circuitgen.montecarlo.run_figures import as_built_figures
    dst = _copy(built, tmp_path, "thousand")
    code, out, err = _run(["montecarlo", str(dst), "--runs", "1000", "--seed", "2",
                           "--workers", "2", "--no-worst-case"])
    assert code == 0, err
    runs = json.loads((dst / "montecarlo.json").read_text())["runs"]
    board = read_build(built)
    keys = ("damping_ratio", "damping_db", "bandwidth_hz")
    rows, held = [], []
    for r in runs:
        f = r["figures"]
        if any(f[k] is None or math.isnan(f[k]) for k in keys):
            held.append(r)
            continue
        realized, _ = as_built_figures(board.design, board.circuit.with_values(r["values"]),
                                       board.alpha_requested)
        a, est = ideal.as_built(realized)
        poles = control.poles(ideal.closed_loop(board.design, a, **est)[0])
        pair = poles[np.abs(poles.imag) > 1e-6 * np.abs(poles)]
        z_model = float(np.min(-pair.real / np.abs(pair)))
        assert abs(f["damping_ratio"] - z_model) < 0.01, (r["index"], f["damping_ratio"], z_model)
        rows.append([f[k] for k in keys])
    x = np.array(rows)
    dev = np.abs(x / np.median(x, axis=0) - 1).max(axis=0)
    assert dev[1] < 0.03 and dev[2] < 0.02, dev
    assert len(held) < 20
    for r in held:
        assert "DRIVE clamp" in " ".join(r["not_extracted"].values()), r["index"]


@pytest.mark.slow
def test_two_processes_and_worst_case(one_worker, built, ref, tmp_path):
    """--workers 2 gives the same runs (the first W2_RUNS of the module's
    record, two a process) and the statistics of those runs; the worst-case
    high corner of α is the integrator's R and C and DRIVE's isolation
    resistor at their lower ends and k_pos's resistors at the ends that raise
    it, each end being tolerance + TCR bound × 10 K; the corners enclose the
    module's 8-run spread."""
    rec1, _ = one_worker
    dst = _copy(built, tmp_path, "w2")
    code, out, err = _run(["montecarlo", str(dst), "--runs", str(W2_RUNS), "--seed", str(SEED),
                           "--workers", "2"])
    assert code == 0, err
    rec2 = json.loads((dst / "montecarlo.json").read_text())
    assert rec2["runs"] == rec1["runs"][:W2_RUNS]
    for k, st in rec2["statistics"].items():          # numpy on the same runs
        x = np.array([r["figures"][k] for r in rec1["runs"][:W2_RUNS]], dtype=float)
        assert st["mean"] == pytest.approx(x.mean(), rel=1e-12, abs=1e-300), k
        assert st["std"] == pytest.approx(x.std(ddof=1), rel=1e-9, abs=1e-300), k
        assert st["q0.999"] == pytest.approx(np.quantile(x, 0.999), rel=1e-12, abs=1e-300), k
    from circuitgen.io.readback import read_build
    ckt = read_build(built).circuit
    e_r = 0.01 + TCR["thin_film_1pct"][0] * 10
    e_c = 0.05 + TCR["c0g"][0] * 10
    e_m = 0.001 + TCR["thin_film_0p1pct"][0] * 10
    v = {c.role: c.value for c in ckt.components if c.value}
    hi = (_k_pos(v["err.r1"] * (1 - e_m), v["err.r2"] * (1 + e_m), v["err.r3"] * (1 - e_m),
                 v["err.r4"] * (1 + e_m)) * _iso(v["drive.riso"] * (1 - e_r))
          / (v["int.r"] * (1 - e_r) * v["int.c"] * (1 - e_c)))
    wc = rec2["worst_case"]
    assert wc["alpha"]["high"] == pytest.approx(hi, rel=1e-12)
    assert set(wc["alpha"]["high_values"]) == {
        ref[r] for r in ("err.r1", "err.r2", "err.r3", "err.r4", "int.r", "int.c", "drive.riso")}
    # the corners enclose the spread; the hurting bandwidth corner is its low one
    for k in ("alpha", "fc_hz", "g_h", "g_l"):
        assert wc[k]["low"] <= rec1["statistics"][k]["q0.001"]
        assert wc[k]["high"] >= rec1["statistics"][k]["q0.999"]
    assert wc["bandwidth_hz"]["worst"] == wc["bandwidth_hz"]["low"]


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_dask_cluster_gives_the_same_runs(one_worker, built, tmp_path):
    """A scheduler and a worker as separate processes on 127.0.0.1 (the
    worker imports circuitgen when the plan reaches it): the cluster's first
    DASK_RUNS runs are the local record's, figure for figure."""
    rec1, _ = one_worker
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    logs = tmp_path / "logs"
    logs.mkdir()
    procs = []

    def start(args, name):
        fh = open(logs / name, "w")
        procs.append((subprocess.Popen([dask] + args, cwd=tmp_path, env=env, stdout=fh,
                                       stderr=subprocess.STDOUT), fh))

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
              "scheduler.log")
        start(["worker", addr, "--nworkers", "1", "--nthreads", "1", "--no-nanny",
               "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "10"], "worker.log")
        from distributed import Client
        with Client(addr, timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
            # one worker, the process started here
            assert list(client.run(os.getpid).values()) == [procs[1][0].pid]
        dst = _copy(built, tmp_path, "dask")
        code, out, err = _run(["montecarlo", str(dst), "--runs", str(DASK_RUNS), "--seed",
                               str(SEED), "--scheduler", addr, "--no-worst-case"])
        assert code == 0, err
        rec3 = json.loads((dst / "montecarlo.json").read_text())
        assert rec3["runs"] == rec1["runs"][:DASK_RUNS]
        assert rec3["timing"]["scheduler"] == addr and f"scheduler {addr}" in out
    finally:
        # the worker first (a worker whose scheduler is gone retries for its
        # death timeout), then the scheduler; SIGKILL after 15 s
        for p, fh in reversed(procs):
            p.terminate()
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
            fh.close()


@pytest.mark.parametrize("args, param", [
    (["--runs", "0"], "--runs = 0"), (["--runs", "many"], "--runs = many"),
    (["--seed", "-1"], "--seed = -1"), (["--workers", "0"], "--workers = 0"),
    (["--temperature", "40,30"], "--temperature = 40,30"),
    (["--temperature", "warm"], "--temperature = warm"),
    (["--min-yield", "1.5"], "--min-yield = 1.5"),
    (["--scheduler", "localhost"], "--scheduler = localhost")])
def test_bad_input_is_one_line_and_writes_nothing(built, tmp_path, args, param):
    dst = _copy(built, tmp_path, "bad")
    before = sorted(p.name for p in dst.iterdir())
    code, out, err = _run(["montecarlo", str(dst)] + args)
    assert code == 2
    assert err.startswith(f"circuitgen: error: {param}: ") and err.count("\n") == 1
    assert sorted(p.name for p in dst.iterdir()) == before


def test_min_yield_not_met_is_exit_1(one_worker_run):
    """--min-yield 0.5 against the module's yield: exit 1 below it, the
    record written all the same."""
    code, rec, out, err = one_worker_run
    assert (code == 1) == (rec["yield"] < 0.5), err
    if code == 1:
        assert "below --min-yield" in out and "most failed: " in out


def test_the_criteria_are_verifys_pass_fail_checks(one_worker, built, ref, plan):
    """With no [spec] set the runs are held to verify's PASS/FAIL checks by
    their ids, no paper figure (INFO in verify) among them. α's and f_c's
    realization fail exactly the runs whose α (their own R, C, k_pos and
    R_iso) or f_c = 1/(2π R C) is, by hand, more than 1 % from the request
    (verify's E96 limit), f_hp's those whose 1/(2π R_b C_s) is; a run fails
    when a criterion fails, and the yield is the share of runs none fails.
    A run that passes every criterion checkable by hand here (those three,
    its bridge's untrimmed offset ≤ 1 µm and its DRIVE inside the clamps'
    window) is counted as passing: the module's runs that do, and the
    nominal board as a run (its α, f_c, f_hp within the limit by hand, its
    bridge balanced: d = 0), so with no [spec] key the yield is not 0 by
    construction. (The yield itself, ≈ 9 % of 1000 runs: the 5 %
    capacitors and the 100 MΩ bias move α, f_c and f_hp past 1 %, is
    scripts/bench_montecarlo.py's: 7.2 % of seed 1; 8 runs give 0 with odds ≈ 0.5.)"""
    from circuitgen.analysis.clamp import clamp_figures
    from circuitgen.io.readback import read_build
    from circuitgen.model.figures import check_figure
    from circuitgen.montecarlo.batch import evaluate_batch
    from circuitgen.verify.checks import realization_limit_pct
    rec, _ = one_worker
    crit = rec["criteria"]
    for cid, c in crit.items():
        f = check_figure(cid)                       # a check id of verify's
        assert c["kind"] == f.kind != "info" and c["unit"] == f.unit
    assert not [cid for cid in crit if cid.startswith(("spec.", "paper."))]
    for cid in ("loop.max_pole_real", "loop.op_headroom_v", "netlist.alpha_error_pct",
                "netlist.fc_error_pct", "stages.path_mismatch_pct", "noise.circuit_adds_pct",
                "limits.clamp_margin_v", "closed.evaluation"):
        assert cid in crit
    board = read_build(built)
    d = board.design
    lim = realization_limit_pct(d)
    a_req = board.alpha_requested
    r_b = board.circuit.by_role("force.rbias").ref
    v_b, r_g, s_b = 5.0, 350.0, 0.3633e6 / 2000

    def by_hand(v):
        """{check id: passes} of the criteria checked by hand, for values v."""
        alpha = (_k_pos_of(v, ref) * _iso(v[ref["drive.riso"]])
                 / (v[ref["int.r"]] * v[ref["int.c"]]))
        fc = 1 / (2 * math.pi * v[ref["filter.r"]] * v[ref["filter.c"]])
        f_hp = 1 / (2 * math.pi * v[r_b] * d.force.capacitance_f)
        err = {"alpha": abs(alpha / a_req - 1) * 100, "fc": abs(fc / 10.0 - 1) * 100,
               "f_hp": abs(f_hp / d.f_hp_hz - 1) * 100}
        # f_hp: the input clamp's leakage (≈ 25 TΩ) beside R_b moves it by
        # 1e-5: a run that close to the limit is not judged by hand
        out = {f"netlist.{k}_error_pct": e <= lim for k, e in err.items()
               if k != "f_hp" or abs(e - lim) > 1e-2}
        r_a, r_bb = v[ref["bridge.dummy1"]], v[ref["bridge.dummy2"]]
        d_bridge = -v_b * (r_g / (r_a + r_g) - r_bb / (r_g + r_bb)) / s_b
        cf = clamp_figures(d, board.circuit.with_values(v))
        lo, hi = (w * cf["iso_gain"] for w in cf["window_v"])
        out["inside"] = abs(d_bridge) <= 1e-6 and lo < d_bridge / d.plant.dc_gain_m_per_v < hi
        return out

    for r in rec["runs"]:
        hand = by_hand(r["values"])
        for cid, ok in hand.items():
            if cid != "inside":
                assert r["checks"][cid] == ok, (r["index"], cid)
        assert r["passed"] == all(r["checks"].values()) == (not r["failed"])
        if all(hand.values()) and len(hand) == 4:
            assert r["passed"], (r["index"], r["failed"])
    assert rec["yield"] == sum(not r["failed"] for r in rec["runs"]) / RUNS
    for cid, n in rec["failures"].items():
        assert n == sum(not r["checks"][cid] for r in rec["runs"])
    # the nominal board as a run: every criterion passes
    nominal = {c.ref: c.value for c in board.circuit.components if c.kind in ("R", "C")}
    hand = by_hand(nominal)
    assert all(hand.values()) and len(hand) == 4, hand
    [(_i, _figs, notes, checks)] = evaluate_batch(plan, [(0, nominal)])
    assert not notes and checks and [c.id for c in checks if not c.passed] == []
    # every criterion made (closed.evaluation only where figures are missing)
    assert {c.id for c in checks if c.kind != "info"} == set(crit) - {"closed.evaluation"}


def test_a_spec_key_set_fails_runs(built, tmp_path):
    """[spec] bandwidth_hz set (as a design file's key: design.json's
    spec_required) to the median of the module's 8 runs: spec.bandwidth_hz
    becomes a criterion, and fails exactly the runs below it."""
    dst = _copy(built, tmp_path, "spec")
    rec0 = json.loads((built / "montecarlo.json").read_text())
    bw = sorted(r["figures"]["bandwidth_hz"] for r in rec0["runs"])
    limit = (bw[3] + bw[4]) / 2
    dj = json.loads((dst / "design.json").read_text())
    dj["inputs"]["spec"]["bandwidth_hz"] = limit
    dj["inputs"]["spec_required"] = ["bandwidth_hz"]
    (dst / "design.json").write_text(json.dumps(dj, indent=1))
    code, out, err = _run(["montecarlo", str(dst), "--runs", str(RUNS), "--seed", str(SEED),
                           "--no-worst-case"])
    assert code == 0, err
    rec = json.loads((dst / "montecarlo.json").read_text())
    assert rec["criteria"]["spec.bandwidth_hz"]["limit"] == limit
    assert "bandwidth_hz" in rec["criteria_source"]
    low = [r["figures"]["bandwidth_hz"] < limit for r in rec["runs"]]
    assert sum(low) == 4
    assert [not r["checks"]["spec.bandwidth_hz"] for r in rec["runs"]] == low
    assert rec["failures"]["spec.bandwidth_hz"] == 4
    assert all(not r["passed"] for r, lo in zip(rec["runs"], low) if lo)


def test_report_section_from_montecarlo_json(one_worker, built):
    """The report's Monte Carlo section: the yield and one row per
    requirement with its failing runs counted from the runs, and the
    histograms as a PNG."""
    from circuitgen.io.readback import read_build
    from circuitgen.report import montecarlo_section
    rec, _ = one_worker
    html_text, pngs = montecarlo_section(built, read_build(built).digest)
    assert f"yield {rec['yield']:.1%}" in html_text
    for k in rec["criteria"]:
        failing = sum(not r["checks"][k] for r in rec["runs"])
        assert f"<td>{k}</td>" in html_text
        assert f"<td>{failing}</td>" in html_text
    [png] = pngs.values()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # a record of other netlists is named, not drawn
    other, none = montecarlo_section(built, "0" * 64)
    assert "other netlists" in other and none == {}


@pytest.fixture(scope="module")
def plan(built, ngspice):
    from circuitgen.io.readback import read_build
    from circuitgen.montecarlo.batch import make_plan
    return make_plan(read_build(built))


def test_a_run_held_by_the_drive_clamp_has_no_loop_figures(built, ref, plan):
    """Runs 251 and 534 of seed 1 (issue 18, then runs 95 and 484: damping
    4.1 / 2.7 dB, ζ 1.21 / 1.51, bandwidth ≈ 3.9 kHz, counted as passing
    ζ ≥ 0.557; the runs moved when the force sensor's presence detection
    added parts, whose draws come before every TCR and the temperature): their
    completion resistors' imbalance asks, by the bridge formula, for a
    DRIVE below the lower DRIVE clamp's threshold at REF = 0, so the clamp
    holds the loop there and ngspice's small-signal REF→d is the clamp's,
    not the loop's. Their bandwidth, damping and ζ are NaN with the reason,
    and the run fails; run 3 (inside the window) keeps its figures."""
    from circuitgen.analysis.clamp import clamp_figures
    from circuitgen.io.readback import read_build
    from circuitgen.montecarlo.batch import evaluate_batch
    board = read_build(built)
    d = board.design
    draws = draw_runs(board.circuit, 535, 1)
    cf = clamp_figures(d, board.circuit)
    lo_drive = cf["window_v"][0] * cf["iso_gain"]          # the lower threshold at DRIVE
    v_b, r_g, s_b = 5.0, 350.0, 0.3633e6 / 2000
    for i, held in ((251, True), (534, True), (3, False)):
        v = draws[i].values
        r_a, r_b = v[ref["bridge.dummy1"]], v[ref["bridge.dummy2"]]
        d_bridge = -v_b * (r_g / (r_a + r_g) - r_b / (r_g + r_b)) / s_b
        assert (d_bridge / d.plant.dc_gain_m_per_v < lo_drive) == held
        [(index, figs, notes, checks)] = evaluate_batch(plan, [(i, v)])
        assert index == i
        # verify's row for figures that could not be computed fails the run
        assert ("closed.evaluation" in {c.id for c in checks if not c.passed}) == held
        for k in ("bandwidth_hz", "damping_db", "damping_ratio"):
            if held:
                assert math.isnan(figs[k]), (i, k, figs[k])
                assert "clamp_lo.amp" in notes[k] and "engaged" in notes[k]
            else:
                assert math.isfinite(figs[k]) and not notes
        if not held:
            assert figs["damping_ratio"] == pytest.approx(0.44, abs=0.03)
            assert figs["damping_db"] == pytest.approx(32.0, abs=1.0)


def test_an_unreachable_scheduler_fails_within_5_s(built, tmp_path):
    """Nothing listens on the port: one line, exit 2, within the 5 s the
    issue allows (it took 31 s), nothing written."""
    import time
    dst = _copy(built, tmp_path, "nosched")
    before = sorted(p.name for p in dst.iterdir())
    addr = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.monotonic()
    code, out, err = _run(["montecarlo", str(dst), "--runs", "2", "--scheduler", addr])
    assert time.monotonic() - t0 < 5.0
    assert code == 2 and err.startswith(f"circuitgen: error: --scheduler = {addr}: ")
    assert err.count("\n") == 1 and sorted(p.name for p in dst.iterdir()) == before


def test_a_temperature_below_zero_is_accepted_as_written():
    """--temperature -20,60 (argparse alone takes -20,60 for an option) and
    --temperature=-20,60 both give −20 … 60 °C; the help says so."""
    from circuitgen.cli import _joined_negative_values, _montecarlo_args, parser
    for argv in (["montecarlo", "b", "--temperature", "-20,60"],
                 ["montecarlo", "b", "--temperature=-20,60"]):
        args = parser().parse_args(_joined_negative_values(argv))
        assert _montecarlo_args(args)[4] == (-20.0, 60.0)
    assert "--temperature -20,60" in parser()._subparsers._group_actions[0].choices[
        "montecarlo"].format_help().replace("\n", " ").replace("  ", " ")


def test_runs_of_one_process_are_the_runs_alone(built, plan):
    """Runs 0–3 of seed 1 (in one 4-loop deck, one Newton system, ngspice
    fell to gmin stepping: 12.7 s) evaluated as one batch, one ngspice
    process whose single loop takes each run's values before its own .op
    and .ac: the same figures as each run in a deck of its own, and each
    run's .op displacement its bridge formula's."""
    from circuitgen.io.readback import read_build
    from circuitgen.montecarlo.batch import BATCH_SIZE, bridge_offset_m, evaluate_batch, sweep_deck
    board = read_build(built)
    draws = draw_runs(board.circuit, 4, 1)
    items = [(dr.index, dr.values) for dr in draws]
    together = evaluate_batch(plan, items)
    for (i, figs, notes, _), item in zip(together, items):
        [(j, alone, notes1, _)] = evaluate_batch(plan, [item])
        assert i == j and notes == notes1 == {}
        assert figs == alone
        want = bridge_offset_m(board.design, board.circuit.with_values(item[1]))
        assert figs["dc_displacement_m"] == pytest.approx(want, rel=1e-3, abs=2e-8)
    text = sweep_deck(built, board.design, board.circuit, [v for _, v in items]).text(built)
    # no .op of its own: each run's sweep writes the point it solved (keepopinfo)
    assert text.count(".subckt") == 1 and text.count("\nop\n") == 0
    assert text.count("\nac dec") == 4 and "\n.options keepopinfo\n" in text
    # every drawn part but the capacitors across the ideal supplies (no effect)
    from circuitgen.montecarlo.sampling import across_supplies
    moved = {r for _, v in items for r in v if not across_supplies(board.circuit[r])}
    assert text.count("alter @") == 4 * len(moved) and 0 < len(moved) < len(items[0][1])
    assert BATCH_SIZE >= 4


def test_a_runs_figures_on_its_grid_are_those_on_verifys_grid(built, plan):
    """Each run's .ac is verify's 200 points a decade only in the plan's
    window (the peaks, the −3 dB point and ζ's fitting band f_n/5 … 5 f_n)
    and 20 a decade elsewhere: runs 0–3 and 104 (near the lower DRIVE
    clamp, solved by continuation) of seed 1 give the bandwidth, damping
    and ζ that verify's whole 1001-point grid gives the same run, to 1e-6
    (the issue allows 0.5 %: every point the extraction reads is verify's).
    The window matters: on the coarse points alone the open-loop peak
    (ζ ≈ 0.01) is missed, by more than 0.5 %."""
    from dataclasses import replace
    from circuitgen.io.readback import read_build
    from circuitgen.montecarlo.batch import AC_COARSE, evaluate_batch
    board = read_build(built)
    fa, fb = plan.ac_window_hz
    assert 1 < fa < fb < 1e5
    draws = draw_runs(board.circuit, 105, 1)
    items = [(i, draws[i].values) for i in (0, 1, 2, 3, 104)]
    ours = evaluate_batch(plan, items)
    full = evaluate_batch(replace(plan, ac_window_hz=None), items)
    keys = ("bandwidth_hz", "damping_db", "damping_ratio")
    for (i, figs, notes, _), (j, want, notes1, _) in zip(ours, full):
        assert i == j and not notes and not notes1
        for k in keys:
            assert figs[k] == pytest.approx(want[k], rel=1e-6), (i, k)
    coarse = evaluate_batch(replace(plan, ac_window_hz=(fa, fa * 10 ** (1 / 200))), items[:1])
    assert coarse[0][1]["damping_db"] != pytest.approx(full[0][1]["damping_db"], rel=5e-3)
    assert AC_COARSE.split()[2] == "20"


def test_the_runs_decks_are_the_models_without_noise_generators(built, plan):
    """The runs run no .noise: the plan's models.lib is the build's without
    its noise generators (emit.models.NOISELESS; 176 circuit equations
    where the reference loop had 312). Runs 0, 1 and 63 of seed 1 (63 near
    the lower DRIVE clamp, walked) give the figures the build's own
    models.lib gives to 1e-4 (ngspice's Newton stops within reltol 1e-3 of
    either system's point; measured over runs 0-319: 6.6e-5 for the DC
    displacement, 2.8e-5 for ζ) and every check the same verdict. A
    models.lib edited by hand is the one simulated."""
    from dataclasses import replace
    from circuitgen.emit.models import NOISELESS, models_text
    from circuitgen.io.folder import MODELS_FILE
    from circuitgen.io.readback import read_build
    from circuitgen.montecarlo.batch import evaluate_batch, sweep_models
    board = read_build(built)
    own = (built / MODELS_FILE).read_text(encoding="utf-8")
    assert plan.files[MODELS_FILE] == models_text(board.design, noise=False) != own
    assert NOISELESS in plan.files[MODELS_FILE] and NOISELESS not in own
    edited = own + "* a line of the user's\n"
    assert sweep_models(board, edited) == edited
    draws = draw_runs(board.circuit, 64, 1)
    items = [(i, draws[i].values) for i in (0, 1, 63)]
    ours = evaluate_batch(plan, items)
    theirs = evaluate_batch(replace(plan, files={**plan.files, MODELS_FILE: own}), items)
    for (i, figs, notes, checks), (j, want, notes1, checks1) in zip(ours, theirs):
        assert i == j and notes == notes1 == {}
        assert set(figs) == set(want)
        for k, v in figs.items():
            assert v == pytest.approx(want[k], rel=1e-4, abs=1e-15), (i, k)
        assert [(c.id, c.passed) for c in checks] == [(c.id, c.passed) for c in checks1]


def test_a_run_near_the_clamp_is_solved_by_continuation(built, plan, monkeypatch):
    """Run 63 of seed 1 asks DRIVE −1.02 V, 0.04 V inside the lower clamp's
    threshold (run 104's −1.04 V before the force sensor's presence
    detection added parts, whose draws come before every TCR): swept from the nominal point its Newton failed (gmin, source
    stepping, ngspice's transient fallback). It is not swept
    (montecarlo.batch.near_clamp) but walked there by REF, and without any
    transient start-up (_resolve) its .op is its bridge formula's and its
    loop figures the loop's (ζ ≈ 0.44)."""
    import circuitgen.montecarlo.batch as mb
    from circuitgen.io.readback import read_build
    board = read_build(built)
    v = draw_runs(board.circuit, 64, 1)[63].values
    ckt = board.circuit.with_values(v)
    assert mb.near_clamp(board.design, ckt)
    assert not mb.near_clamp(board.design, board.circuit)

    def no_resolve(*a, **k):
        raise AssertionError("transient start-up used")
    monkeypatch.setattr(mb, "_resolve", no_resolve)
    [(_, figs, notes, _)] = mb.evaluate_batch(plan, [(63, v)])
    assert not notes
    want = mb.bridge_offset_m(board.design, ckt)
    assert figs["dc_displacement_m"] == pytest.approx(want, rel=mb.OP_MATCH[0], abs=mb.OP_MATCH[1])
    assert figs["damping_ratio"] == pytest.approx(0.44, abs=0.03)


def test_batches_are_fixed_by_the_number_of_runs_and_end_small():
    """1000 runs: 30 batches of 32 (BATCH_SIZE), then the last 40 in
    batches of 8 (TAIL_BATCH_SIZE), so two workers end within a small batch
    of each other; every run once, in order; 20 runs: 8, 8, 4."""
    from circuitgen.montecarlo import TAIL_RUNS, _batches
    from circuitgen.montecarlo.batch import BATCH_SIZE, TAIL_BATCH_SIZE
    items = [(i, {}) for i in range(1000)]
    sizes = [len(b) for b in _batches(items, BATCH_SIZE)]
    assert (BATCH_SIZE, TAIL_BATCH_SIZE, TAIL_RUNS) == (32, 8, 64)
    assert sizes == [32] * 30 + [8] * 5
    assert [i for b in _batches(items, BATCH_SIZE) for i, _ in b] == list(range(1000))
    assert [len(b) for b in _batches(items[:20], BATCH_SIZE)] == [8, 8, 4]


@pytest.mark.slow
def test_the_nominal_op_without_gmin_stepping_is_ngspices_whole_sequence(built, ngspice,
                                                                           tmp_path):
    """The plan's nominal .op runs with gminsteps=0 first (source stepping
    alone: 0.3 s of CPU, not 1.2): its nodeset is the one ngspice's whole
    sequence (Newton, dynamic and true gmin stepping, source stepping)
    gives, every node within 1 µV (measured: to the last bit)."""
    import circuitgen.montecarlo.batch as mb
    from circuitgen.io.readback import read_build
    from circuitgen.sim.runner import Runner
    board = read_build(built)
    (tmp_path / "fast").mkdir()
    fast = mb._nominal_op(board, board.folder, tmp_path / "fast")
    # found without the fallback (the whole sequence's deck is not written)
    assert (tmp_path / "fast" / "first" / "mc_batch.op1.raw").exists()
    assert not (tmp_path / "fast" / "mc_batch.cir").exists()
    deck = mb.batch_deck(board.folder, board.design, [board.circuit], analyses=(".op",))
    deck.saves = []
    (tmp_path / "whole").mkdir()
    whole = Runner(tmp_path / "whole", jobs=1).run_all([deck])["mc_batch"]["op"][0]
    assert mb.NOMINAL_OP_FIRST == ".options gminsteps=0"
    assert fast and set(fast) <= set(whole)
    for k, v in fast.items():
        assert v == pytest.approx(float(np.real(whole[k][0])), abs=1e-6), k


@pytest.mark.parametrize("z_scale, w_scale", [(1.3, 1.05), (0.6, 0.97)])
def test_dominant_fit_finds_a_pair_moved_by_hand(z_scale, w_scale):
    """verify's and Monte Carlo's ζ extraction (dominant_fit, with its exact
    Jacobian): a response made by hand from the reference design's ideal
    closed loop with its least-damped pair moved to (ζ', ω_n') gives back
    (ζ', ω_n') and the model's own pair, on verify's 200-a-decade points."""
    import control
    from circuitgen.analysis.response import dominant_fit
    from circuitgen.model import ideal
    from circuitgen.model.design import Design
    d = Design(alpha=7700.0, fc_hz=10.0)
    num, _n, den = ideal.closed_loop_polynomials(d, 7700.0)
    gcl = control.tf(num, den)
    p = np.roots(den)
    pair = p[np.abs(p.imag) > 1e-6 * np.abs(p)]
    p0 = pair[np.argmin(-pair.real / np.abs(pair))]
    wn0, z0 = abs(p0), -p0.real / abs(p0)
    z1, wn1 = z0 * z_scale, wn0 * w_scale
    f = np.logspace(0, 5, 1001)
    s = 2j * np.pi * f
    h = ideal.response(gcl, f) * (s ** 2 + 2 * z0 * wn0 * s + wn0 ** 2) \
        / (s ** 2 + 2 * z1 * wn1 * s + wn1 ** 2)
    z, wn, zm, wnm = dominant_fit(f, h, gcl)
    assert (zm, wnm) == pytest.approx((z0, wn0), rel=1e-9)
    assert (z, wn) == pytest.approx((z1, wn1), rel=1e-7)
