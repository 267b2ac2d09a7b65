"""circuitgen verify: prove a built board in ngspice against the ideal
transfer functions (python-control), the paper's closed loop and its noise
budget. Every figure carries its tolerance and why."""

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import control
import numpy as np

from . import ideal
from .bench import channel_bench, loop_bench
from .build import DESIGN_FILE
from .design import design_from_dict, validate
from .netlist import CHANNEL_FILE, MODELS_FILE, channel_text, models_text
from .synth import synthesize
from .errors import BuildFolderError, SimulationError
from .models import KT4
from .output import write_atomic
from .spice import Ngspice

__all__ = ["Check", "VerifyResult", "verify", "table", "triangle_segments",
           "simulate_triangle", "VERIFY_FILE",
           "PAPER"]

VERIFY_FILE = "verify.json"

#: The paper's reported figures (section or figure) for the comparison rows.
PAPER = {
    "resonance_hz": (2400.0, "§2"),
    "damping_db": (33.0, "§6, Fig. 12"),
    "bandwidth_hz": (1800.0, "§6, Fig. 12"),
    "damping_ratio": (0.557, "Fig. 13"),
    "sigma_m": (0.11e-9, "Eq. 29"),
    "noise_pp_m": (0.67e-9, "Eq. 29"),
    "tri_ol_pp_m": (45e-9, "Fig. 15"), "tri_ol_rms_m": (10e-9, "Fig. 15"),
    "tri_cl_pp_m": (6.7e-9, "Fig. 15"), "tri_cl_rms_m": (1.9e-9, "Fig. 15"),
    "strain_noise_m": (20e-12, "§3.2, Fig. 5"),
}


@dataclass
class Check:
    group: str
    name: str
    value: float
    limit: float
    unit: str
    kind: str = "max"        # 'max': value ≤ limit; 'min': value ≥ limit; 'info'
    reference: float = None  # the figure compared with (ideal or paper)
    why: str = ""

    def __post_init__(self):
        self.value = float(np.real(self.value))
        self.limit = float(self.limit)
        if self.reference is not None:
            self.reference = float(np.real(self.reference))

    @property
    def passed(self):
        if self.kind == "info":
            return True
        if not math.isfinite(self.value):
            return False
        return self.value <= self.limit if self.kind == "max" else self.value >= self.limit

    def as_dict(self):
        d = asdict(self)
        d["status"] = "INFO" if self.kind == "info" else ("PASS" if self.passed else "FAIL")
        return d


@dataclass
class VerifyResult:
    checks: list = field(default_factory=list)
    figures: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)

    @property
    def passed(self):
        return all(c.passed for c in self.checks)


# --------------------------------------------------------------------------
def _load(build_dir):
    """The design of a build folder; errors if it is missing or does not
    match its netlists."""
    d = Path(build_dir)
    path = d / DESIGN_FILE
    if not d.is_dir():
        raise BuildFolderError(f"DIR = {d}: no such folder (run circuitgen build first)")
    if not path.exists():
        raise BuildFolderError(f"DIR = {d}: no design.json there (run circuitgen build --out {d})")
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
        design = design_from_dict(rec["inputs"], origin=str(path))
        design = replace(design, alpha=rec["realized"]["alpha"]["requested"])
    except (ValueError, KeyError, TypeError) as exc:
        raise BuildFolderError(f"{path}: not a circuitgen design.json ({exc})") from None
    syn = synthesize(validate(design))
    for name, text in ((CHANNEL_FILE, channel_text(syn)), (MODELS_FILE, models_text(design))):
        p = d / name
        if not p.exists():
            raise BuildFolderError(f"DIR = {d}: {name} missing")
        if p.read_text(encoding="utf-8") != text:
            raise BuildFolderError(f"{p}: does not match design.json (edited by hand, or built "
                                  f"by another circuitgen); rebuild with circuitgen build")
    return syn


class _Sim:
    """Runs decks and keeps the time ngspice itself takes."""

    def __init__(self):
        self.ng = Ngspice.get()
        self.seconds = 0.0
        self.runs = 0

    def run(self, deck):
        t = time.perf_counter()
        try:
            return dict(self.ng.run(deck))
        finally:
            self.seconds += time.perf_counter() - t
            self.runs += 1

    def ac(self, deck):
        plots = self.run(deck)
        v = next(v for n, v in plots.items() if n.startswith("ac"))
        return np.real(v["frequency"]), v


def _at(f, y, f0):
    lf = np.log(f)
    return np.interp(np.log(f0), lf, np.real(y)) + 1j * np.interp(np.log(f0), lf, np.imag(y))


def _path_errors(f, sim, ideal_resp, passband):
    """Max complex error normalised to the pass band, and the max magnitude
    (dB) and phase (°) errors where the path is within 20 dB of it."""
    norm = np.max(np.abs(sim - ideal_resp)) / passband
    live = np.abs(ideal_resp) >= 0.1 * passband
    ratio = sim[live] / ideal_resp[live]
    return float(norm), float(np.max(np.abs(ideal.db(ratio)))), float(np.max(np.abs(np.angle(ratio, deg=True))))


# --------------------------------------------------------------------------
def _realization_limit(d):
    """% within which α and f_c are realized: 1 % with E96 (the build's
    promise), 3 % with E24 (its steps are four times coarser)."""
    return 1.0 if d.board.resistor_series == "E96" else 3.0


def _flatness_at_corner(sim, out, syn, ac, f_lo, r_sign, c_sign):
    """|F_H + F_L| flatness (dB) of the channel with the filter's R and C
    moved to a tolerance corner, from a copy of channel.cir (DIR untouched)."""
    import tempfile
    from .units import spice_value
    d = syn.design
    r = syn.circuit.by_role("filter.r")
    c = syn.circuit.by_role("filter.c")
    lines = []
    for ln in (Path(out) / "channel.cir").read_text(encoding="utf-8").splitlines():
        tok = ln.split()
        for comp, sign in ((r, r_sign), (c, c_sign)):
            if tok and tok[0] == comp.ref:
                ln = f"{comp.ref} {tok[1]} {tok[2]} " \
                     f"{spice_value(comp.value * (1 + sign * comp.tolerance), 6)}"
        lines.append(ln)
    with tempfile.TemporaryDirectory() as tmp:
        ch = Path(tmp) / "channel.cir"
        ch.write_text("\n".join(lines) + "\n", encoding="utf-8")
        fs, vs = sim.ac(channel_bench(out, d, strain_ac=1e-3, force="direct", analyses=[ac],
                                      channel_file=ch))
        _, vf = sim.ac(channel_bench(out, d, force="direct", force_ac=1.0, analyses=[ac],
                                     channel_file=ch))
    hs = vs["pos"] / (vs["sgp"] - vs["sgn"])
    hf = vf["pos"] / vf["fsense"]
    fc_b = 1 / (2 * math.pi * r.value * (1 + r_sign * r.tolerance) * c.value
                * (1 + c_sign * c.tolerance))
    fl = hs / _at(fs, hs, f_lo)
    fh = hf / _at(fs, hf, 1e4) * ideal.response(ideal.filters(fc_b)[1], [1e4])[0]
    s = (fl + fh)[(fs >= 0.01) & (fs <= 1e4)]
    return float(ideal.db(s).max() - ideal.db(s).min())


def _stage_checks(sim, out, syn, res):
    d = syn.design
    add = res.checks.append
    ac = ".ac dec 40 0.01 100k"
    f, v = sim.ac(channel_bench(out, d, ref_ac=1.0, force="direct", analyses=[ac]))
    h = v["drive"] / (v["ref"] - v["pos"])
    a = d.alpha
    hi = a / (1j * 2 * np.pi * f)
    e_db = np.abs(ideal.db(h / hi))
    e_ph = np.abs(np.angle(h / hi, deg=True))
    alpha_meas = float(np.median(np.abs(h[(f >= 1) & (f <= 1e3)]) * 2 * np.pi * f[(f >= 1) & (f <= 1e3)]))
    add(Check("AC stages", "integrator α (1 Hz–1 kHz)", alpha_meas, a, "1/s", "info", a,
              "measured |DRIVE/(REF−POS)|·ω, against the requested α"))
    lim = _realization_limit(d)
    add(Check("AC stages", "integrator α error", abs(alpha_meas / a - 1) * 100, lim, "%",
              why="E-series realization (≤ 1 % with E96, ≤ 3 % with E24) plus finite A_ol"))
    # an op-amp integrator leaks below ω = α/A_ol and lags by f/GBW near 100 kHz
    from .parts import PARTS
    op = PARTS[syn.circuit.by_role("int.amp").part]
    leak = a / (10 ** (op.aol_db / 20) * 2 * np.pi * 0.01)
    # lag at 100 kHz: f/GBW for the integrator, 2·f/GBW for the difference amplifier
    # (noise gain 2) that forms REF − POS
    ph_lim = math.degrees(math.atan(leak) + 3 * 1e5 / op.gbw_hz) + 1.0
    db_lim = 20 * math.log10(math.sqrt(1 + leak ** 2) * (1 + lim / 100)) + 0.05
    add(Check("AC stages", "integrator |H| error 0.01 Hz–100 kHz", float(e_db.max()), db_lim, "dB",
              why=f"realization ≤ {lim:g} % plus the A_ol leak (α/A_ol = {leak * 2 * np.pi * 0.01:.3g} "
                  "rad/s) at 0.01 Hz, + 0.05 dB"))
    add(Check("AC stages", "integrator phase error 0.01 Hz–100 kHz", float(e_ph.max()), ph_lim, "°",
              why=f"A_ol leak at 0.01 Hz ({math.degrees(math.atan(leak)):.2g}°) and 3·f/GBW at "
                  f"100 kHz ({math.degrees(3e5 / op.gbw_hz):.2g}°: integrator and difference "
                  "amplifier), + 1°"))

    # the paths are swept from f_c/1000 so that each is normalised where its
    # filter has left it (F_L(f_lo) = 1 within 0.06°)
    f_lo = min(0.01, d.fc_hz / 1000)
    ac_lo = f".ac dec 40 {f_lo:.6g} 100k"
    fs, vs = sim.ac(channel_bench(out, d, strain_ac=1e-3, force="direct", analyses=[ac_lo]))
    diff = vs["sgp"] - vs["sgn"]
    gain = vs["x1.sg"] / diff
    band = (fs >= 0.01) & (fs <= 1e3)
    g_err = float(np.max(np.abs(np.abs(gain[band]) / d.strain.amp_gain - 1)) * 100)
    add(Check("AC stages", "bridge amplifier gain error 0.01 Hz–1 kHz", g_err, 1.0, "%",
              reference=d.strain.amp_gain, why="RG from E96 (0.28 %) and finite loop gain"))
    loss = -ideal.db(gain / gain[0])
    bw = math.exp(np.interp(3.0103, loss, np.log(fs))) if loss.max() > 3.0103 else float("nan")
    res.figures["bridge_amp_bandwidth_hz"] = bw
    add(Check("AC stages", "bridge amplifier −3 dB bandwidth", bw, 1e4, "Hz", "info",
              why="the in-amp's gain-bandwidth at G ≈ 2000; F_L has cut the strain path by "
                  "60 dB there"))
    hs = vs["pos"] / diff
    ff, vf = sim.ac(channel_bench(out, d, force="direct", force_ac=1.0, analyses=[ac_lo]))
    hf = vf["pos"] / vf["fsense"]
    il, ih = ideal.filters(d.fc_hz)
    sel = fs >= 0.01
    for name, hsim, tf, pb in (("strain path POS/(SGP−SGN)", hs, d.strain.amp_gain * d.g_l * il,
                                d.strain.amp_gain * d.g_l),
                               ("force path POS/FSENSE", hf, d.g_h * ih, d.g_h)):
        n, edb, eph = _path_errors(fs[sel], hsim[sel], ideal.response(tf, fs[sel]), pb)
        add(Check("AC stages", f"{name}: complex error / pass band, 0.01 Hz–100 kHz", n * 100,
                  6.0, "%", why="g and fc realization (≤ 0.4 %, ≤ 1 %) plus the op-amps' poles "
                                "(GBW/noise gain), ≈ 2° = 3.5 % on the force path at 100 kHz"))
        add(Check("AC stages", f"{name}: |H| error in band", edb, 0.15, "dB",
                  why="within 20 dB of the pass band; realization ≤ 1 %"))
        add(Check("AC stages", f"{name}: phase error in band", eph, 3.0, "°",
                  why="fc realization (≤ 0.6°) and op-amp/in-amp poles near 100 kHz"))
    # each path over its own pass band: the strain path at f_lo, the force
    # path at 10 kHz with F_H's remaining phase there (f_c/10 kHz rad) restored
    fc_b = syn.realized["fc"]["realized"]
    fl = hs / _at(fs, hs, f_lo)
    fh = hf / _at(fs, hf, 1e4) * ideal.response(ideal.filters(fc_b)[1], [1e4])[0]
    r = np.log(np.abs(fl) / np.abs(fh))
    i = int(np.where(np.diff(np.sign(r)))[0][0])
    lf = np.log(fs)
    fc = math.exp(lf[i] - r[i] * (lf[i + 1] - lf[i]) / (r[i + 1] - r[i]))
    res.figures["fc_measured_hz"] = fc
    add(Check("AC stages", "crossover fc error", abs(fc / d.fc_hz - 1) * 100,
              _realization_limit(d), "%", reference=d.fc_hz,
              why="R × C from the series: within 1 % with E96, 3 % with E24"))
    s = (fl + fh)[(fs >= 0.01) & (fs <= 1e4)]
    flat = float(ideal.db(s).max() - ideal.db(s).min())
    add(Check("AC stages", "|F_H + F_L| flatness 0.01 Hz–10 kHz", flat, 0.05, "dB",
              why="one-RC topology: F_H + F_L = 1 for any R, C"))
    worst = max(_flatness_at_corner(sim, out, syn, ac_lo, f_lo, rf, cf)
                for rf in (-1, 1) for cf in (-1, 1))
    add(Check("AC stages", "|F_H + F_L| flatness with the filter's R and C at their tolerance "
              "corners", worst, 0.05, "dB",
              why=f"R ±{syn.circuit.by_role('filter.r').tolerance * 100:g} %, C "
                  f"±{syn.circuit.by_role('filter.c').tolerance * 100:g} %: f_c moves, the sum "
                  "must not (docs/stages.md)"))
    fp, vp = sim.ac(channel_bench(out, d, force="sensor", force_ac=1.0, analyses=[ac]))
    hp = vp["x1.vf"] / vp["fsrc"]
    lead = float(np.angle(_at(fp, hp, d.fc_hz), deg=True))
    add(Check("AC stages", "force-sensor phase lead at fc", lead, d.limits.max_phase_error_deg,
              "°", reference=math.degrees(math.atan(d.f_hp_hz / d.fc_hz)),
              why="the sensor's high-pass (Eq. 11) must not disturb the blend at fc"))


# --------------------------------------------------------------------------
def _dominant_fit(f, h_sim, cl_tf):
    """ζ and ω_n of the closed loop's least-damped pole pair as seen by
    ngspice: the python-control closed loop with that pair's (ω_n, ζ) freed,
    fitted to the ngspice response by least squares near the resonance."""
    from scipy.optimize import least_squares
    poles = control.poles(cl_tf)
    cplx = poles[np.abs(poles.imag) > 1e-6 * np.abs(poles)]
    p0 = cplx[np.argmin(-cplx.real / np.abs(cplx))]
    wn0, z0 = abs(p0), -p0.real / abs(p0)
    base = ideal.response(cl_tf, f)
    s = 1j * 2 * np.pi * f
    sel = (f > wn0 / (2 * np.pi) / 5) & (f < wn0 / (2 * np.pi) * 5)

    def resid(x):
        wn, z = x
        model = base * (s ** 2 + 2 * z0 * wn0 * s + wn0 ** 2) / (s ** 2 + 2 * z * wn * s + wn ** 2)
        e = np.log(h_sim[sel] / model[sel])
        return np.concatenate([e.real, e.imag])

    sol = least_squares(resid, [wn0, z0], x_scale=[wn0, 0.1])
    return float(sol.x[1]), float(sol.x[0]), float(z0), float(wn0)


def _response_metrics(f, h_ol, h_cl):
    """Open-loop resonance (peak of DRIVE→d), damping (dB), −3 dB bandwidth."""
    ol = np.abs(h_ol) / np.abs(h_ol[0])
    cl = np.abs(h_cl) / np.abs(h_cl[0])
    i = min(max(int(np.argmax(ol)), 1), len(f) - 2)
    lf = np.log(f)
    # parabolic refinement of the peak on the log-frequency axis
    cpk = np.polyfit(lf[i - 1:i + 2], ideal.db(ol[i - 1:i + 2]), 2)
    fpk = math.exp(-cpk[1] / (2 * cpk[0])) if cpk[0] < 0 else float(f[i])
    ol_pk = float(np.polyval(cpk, math.log(fpk))) if cpk[0] < 0 else float(ideal.db(ol[i]))
    cl_at = float(ideal.db(np.interp(math.log(fpk), lf, cl)))
    below = np.where(cl < 1 / math.sqrt(2))[0]
    k = int(below[0])
    bw = math.exp(np.interp(-3.0103, [ideal.db(cl[k]), ideal.db(cl[k - 1])], [lf[k], lf[k - 1]]))
    # "damped by 33 dB" (§6) is read as the open-loop peak over the closed-
    # loop peak, both relative to DC (docs/plant-fit.md); the level at the
    # resonance frequency is kept too.
    return {"resonance_hz": fpk, "open_loop_peak_db": ol_pk, "closed_loop_at_resonance_db": cl_at,
            "closed_loop_peak_db": float(ideal.db(cl).max()),
            "damping_db": ol_pk - float(ideal.db(cl).max()),
            "damping_at_resonance_db": ol_pk - cl_at, "bandwidth_hz": bw}


def _loop_checks(sim, out, syn, res):
    d = syn.design
    add = res.checks.append
    ac = ".ac dec 200 1 100k"
    f, vc = sim.ac(loop_bench(out, d, analyses=[ac]))
    _, vo = sim.ac(loop_bench(out, d, analyses=[ac], closed=False))
    h_cl = vc["pd"] / vc["ref"] * 1e-6            # m per REF volt
    h_ol = vo["pd"] / vo["drive"] * 1e-6          # m per DRIVE volt
    a_b, est = ideal.as_built(syn.realized)
    gcl, _ = ideal.closed_loop(d, a_b, **est)
    gol = ideal.plant_displacement(d)
    i_cl, i_ol = ideal.response(gcl, f), ideal.response(gol, f)
    m_sim = _response_metrics(f, h_ol, h_cl)
    m_id = _response_metrics(f, i_ol, i_cl)
    res.figures["closed_loop"] = {"ngspice": m_sim, "python_control": m_id}
    band = f <= 2e4
    dev_db = float(np.max(np.abs(ideal.db(h_cl[band] / i_cl[band]))))
    dev_ph = float(np.max(np.abs(np.angle(h_cl[band] / i_cl[band], deg=True))))
    add(Check("closed loop", "REF→d: ngspice vs python-control |H|, 1 Hz–20 kHz", dev_db, 0.3, "dB",
              why="python-control with the realized α, f_c, g; what differs is the op-amps' "
                  "finite gain and bandwidth"))
    add(Check("closed loop", "REF→d: ngspice vs python-control phase, 1 Hz–20 kHz", dev_ph, 3.0,
              "°", why="as above; the integrator's and buffers' GBW add ≈1° at 20 kHz"))
    for key, name, unit, tol, fmt in (
            ("resonance_hz", "open-loop resonance", "Hz", 0.01, 1.0),
            ("damping_db", "damping of the resonance", "dB", 1.0, None),
            ("bandwidth_hz", "closed-loop −3 dB bandwidth", "Hz", 0.02, 1.0)):
        sv_, iv = m_sim[key], m_id[key]
        err = abs(sv_ - iv) if fmt is None else abs(sv_ / iv - 1) * 100
        add(Check("closed loop", f"{name}: ngspice vs python-control", err,
                  tol if fmt is None else tol * 100, "dB" if fmt is None else "%", reference=iv,
                  why=f"ngspice {sv_:.5g} {unit}, python-control {iv:.5g} {unit}"))
    z_sim, wn_sim, z_id, wn_id = _dominant_fit(f, h_cl, gcl)
    res.figures["damping_ratio"] = {"ngspice_fit": z_sim, "python_control": z_id,
                                    "wn_ngspice_hz": wn_sim / 2 / math.pi,
                                    "wn_python_control_hz": wn_id / 2 / math.pi}
    add(Check("closed loop", "smallest damping ratio: ngspice fit vs python-control",
              abs(z_sim - z_id), 0.02, "", reference=z_id,
              why=f"ζ {z_sim:.4f} (ngspice, least-damped pair fitted) vs {z_id:.4f} (poles)"))
    poles = control.poles(control.feedback(ideal.loop(d, a_b, **est), 1))
    add(Check("closed loop", "largest real part of the closed-loop poles (python-control)",
              float(poles.real.max()), 0.0, "1/s", why="stable: every pole in the left half plane"))
    # stability in ngspice: a 100 nm step settles and stays
    t_end = 20e-3
    plots = sim.run(loop_bench(out, d, ref="PULSE(0 0.1 1m 1u 1u 1 2)",
                               analyses=[f".tran 2u {t_end:g} 0 2u"]))
    v = next(v for n, v in plots.items() if n.startswith("tran"))
    t, x = np.real(v["time"]), np.real(v["pd"])
    late = t > t_end - 5e-3
    settle = float(np.max(np.abs(x[late] - 0.1)) / 0.1 * 100)
    add(Check("closed loop", "step 100 nm: error over the last 5 ms (ngspice .tran)", settle, 2.0,
              "%", why="a stable loop settles; an unstable one grows (AC cannot show it)"))
    res.figures["step"] = {"overshoot_pct": float((x.max() / 0.1 - 1) * 100)}
    for key, label, unit in (("resonance_hz", "resonance", "Hz"), ("damping_db", "damping", "dB"),
                             ("bandwidth_hz", "bandwidth", "Hz")):
        pv, src = PAPER[key]
        add(Check("paper", f"{label} ({src}: {pv:g} {unit})", m_sim[key], pv, unit, "info", pv,
                  "single-mode plant; see docs/plant-fit.md for what is left"))
    pv, src = PAPER["damping_ratio"]
    add(Check("paper", f"damping ratio ({src}: {pv:g})", z_sim, pv, "", "info", pv))


# --------------------------------------------------------------------------
def triangle_segments(t, x, period, lag=0.0):
    """The two linear segments of the last full period of a triangle
    response, shifted by the response's lag (the paper leaves the tracking
    lag out), each over the central 90 % of its half period, as (time,
    deviation from the best-fit line)."""
    t0 = t[-1] - period - period / 4 + lag
    segs = []
    for k in range(2):
        a = t0 + k * period / 2
        sel = (t >= a + 0.05 * period / 2) & (t <= a + 0.95 * period / 2)
        c = np.polyfit(t[sel], x[sel], 1)
        segs.append((t[sel], x[sel] - np.polyval(c, t[sel])))
    return segs


def _deviation(t, x, period, lag=0.0):
    """Deviation from linear (p-p, RMS), the worse of the two half periods."""
    segs = triangle_segments(t, x, period, lag)
    return (max(r.max() - r.min() for _, r in segs),
            max(math.sqrt(np.mean(r ** 2)) for _, r in segs))


def _tri_source(amp_v, f0):
    """A triangle of amplitude ``amp_v`` starting at 0 and rising, repeated."""
    per = 1 / f0
    return (f"PWL(0 0 {per / 4:.9g} {amp_v:.9g} {3 * per / 4:.9g} {-amp_v:.9g} "
            f"{per:.9g} 0) r=0")


def _tri(t, amp_v, f0):
    ph = (np.asarray(t) * f0 + 0.25) % 1.0
    return amp_v * (1 - 4 * np.abs(ph - 0.5))


TRI_HZ, TRI_PERIODS = 130.0, 4


def simulate_triangle(sim, out, syn, closed, p_p_m=600e-9):
    """The paper's Fig. 15 stimulus (130 Hz triangle, ``p_p_m`` peak to peak
    of displacement) in ngspice, open or closed loop: (t, displacement in m,
    the ideal system as built, its lag at 130 Hz in s)."""
    d = syn.design
    per = 1 / TRI_HZ
    amp = p_p_m / 2 / d.plant.dc_gain_m_per_v
    plots = sim.run(loop_bench(out, d, ref=_tri_source(amp, TRI_HZ), closed=closed,
                               analyses=[f".tran 2u {TRI_PERIODS * per:g} 0 2u"]))
    v = next(v for n, v in plots.items() if n.startswith("tran"))
    a_b, est = ideal.as_built(syn.realized)
    sysd = ideal.closed_loop(d, a_b, **est)[0] if closed else ideal.plant_displacement(d)
    lag = -float(np.angle(ideal.response(sysd, [TRI_HZ])[0])) / (2 * np.pi * TRI_HZ)
    return np.real(v["time"]), np.real(v["pd"]) * 1e-6, sysd, lag


def _transient_checks(sim, out, syn, res):
    d = syn.design
    add = res.checks.append
    f0, per = TRI_HZ, 1 / TRI_HZ
    amp = 0.3e-6 / d.plant.dc_gain_m_per_v        # 600 nm p-p
    n_per = TRI_PERIODS
    tran = f".tran 2u {n_per * per:g} 0 2u"
    out_fig = {}
    for closed in (False, True):
        t, x, sysd, lag = simulate_triangle(sim, out, syn, closed)
        pp, rms = _deviation(t, x, per, lag)
        # python-control on the same stimulus
        tt = np.linspace(0, n_per * per, 40001)
        u = _tri(tt, amp, f0)
        y = control.forced_response(sysd, tt, u).outputs
        ppi, rmsi = _deviation(tt, y, per, lag)
        tag = "closed" if closed else "open"
        out_fig[tag] = {"pp_m": pp, "rms_m": rms, "python_control_pp_m": ppi,
                        "python_control_rms_m": rmsi}
        add(Check("transient", f"130 Hz triangle, {tag} loop: deviation p-p, ngspice vs python-control",
                  abs(pp / ppi - 1) * 100, 5.0, "%", reference=ppi,
                  why=f"ngspice {pp * 1e9:.3g} nm, python-control {ppi * 1e9:.3g} nm; the "
                      "stimulus is the same; time steps differ (2 µs vs 0.19 µs)"))
        key = "tri_cl" if closed else "tri_ol"
        add(Check("paper", f"triangle {tag} loop p-p ({PAPER[key + '_pp_m'][1]}: "
                  f"{PAPER[key + '_pp_m'][0] * 1e9:g} nm)", pp * 1e9, PAPER[key + "_pp_m"][0] * 1e9,
                  "nm", "info", why=("linear model, no hysteresis: the open loop shows only "
                                     "the resonance's ringing") if not closed else
                  f"the corners' ringing at ζ = {res.figures['damping_ratio']['ngspice_fit']:.2f} "
                  "(the paper's model: 0.557)"))
        add(Check("paper", f"triangle {tag} loop RMS ({PAPER[key + '_rms_m'][1]}: "
                  f"{PAPER[key + '_rms_m'][0] * 1e9:g} nm)", rms * 1e9, PAPER[key + "_rms_m"][0] * 1e9,
                  "nm", "info"))
    res.figures["triangle_130hz_600nm"] = out_fig
    # full range: 10 µm p-p at 130 Hz, every op-amp output inside its swing
    full = 5e-6 / d.plant.dc_gain_m_per_v
    plots = sim.run(loop_bench(out, d, ref=_tri_source(full, f0), analyses=[tran]))
    v = next(v for n, v in plots.items() if n.startswith("tran"))
    from .parts import PARTS
    worst = math.inf
    worst_node = ""
    for c in syn.circuit.components:
        if c.kind != "U" or c.part not in PARTS or not hasattr(PARTS[c.part], "swing_v"):
            continue
        pins = PARTS[c.part].pins
        if "OUT" not in pins:
            continue
        node = c.nodes[pins.index("OUT")]
        key = node.lower() if node.upper() == node else f"x1.{node.lower()}"
        if key not in v:
            key = f"x1.{node.lower()}"
        if key not in v:
            continue
        x = np.real(v[key])
        margin = d.board.supply_v - PARTS[c.part].swing_v - float(np.max(np.abs(x)))
        if margin < worst:
            worst, worst_node = margin, f"{c.ref} {c.part} ({node})"
    add(Check("transient", "10 µm p-p at 130 Hz: smallest output headroom to the swing limit",
              worst, 0.0, "V", "min", why=f"tightest: {worst_node}; no output (integrator included) "
                                        "may reach its swing limit"))


# --------------------------------------------------------------------------
def _ref_of(dev):
    p = dev.split(".")
    if len(p) >= 3 and p[1] == "x1":
        return "U" + p[2][2:] if p[2].startswith("xu") else p[2].upper()
    return p[-1].upper()


def _noise_checks(sim, out, syn, res, fmin=0.1, fmax=100e3):
    d = syn.design
    add = res.checks.append
    um = 1e-6
    # strain path, open: noise at the bridge amplifier output, referred to displacement
    real_gain = syn.realized["bridge_gain"]["realized"]
    s_real = d.strain.sensitivity_v_per_m * real_gain / d.strain.amp_gain   # V per m at SG
    plots = sim.run(channel_bench(out, d, ref_ac=1.0,
                                  analyses=[f".noise v(x1.sg) VREF dec 20 {fmin:g} {fmax:g} 1"]))
    sp = next(v for v in plots.values() if "onoise_spectrum" in v)
    f = np.real(sp["frequency"])
    nd = np.real(sp["onoise_spectrum"]) / s_real
    white = float(_at(f, nd, 1e3).real)
    corner_idx = np.where(nd > math.sqrt(2) * white)[0]
    corner = float(f[corner_idx[-1]]) if len(corner_idx) else float("nan")
    res.figures["strain_noise"] = {"white_m_per_rthz": white, "corner_hz": corner}
    add(Check("noise", "strain path white density (paper §3.2: 20 pm/√Hz)", white * 1e12, 20.0,
              "pm/√Hz", why="bridge 2.41 nV/√Hz and in-amp 1 nV/√Hz at 0.18 nV/pm: must not "
                            "exceed the paper's measured 20 pm/√Hz"))
    add(Check("noise", "strain path 1/f corner (paper: ≈10 Hz)", corner, 10.0, "Hz", "info"))
    # force path: noise at the buffer output against Eq. 10
    plots = sim.run(channel_bench(out, d, ref_ac=1.0,
                                  analyses=[f".noise v(x1.vf) VREF dec 20 {fmin:g} {fmax:g} 1"]))
    sp = next(v for v in plots.values() if "onoise_spectrum" in v)
    ff = np.real(sp["frequency"])
    from .parts import PARTS
    buf = PARTS[d.parts.force_buffer]
    rb = syn.circuit.by_role("force.rbias").value
    i_tot = math.sqrt(buf.in_a ** 2 + KT4 / rb)
    w = 2 * np.pi * ff
    z = rb / np.abs(1 + 1j * w * rb * d.force.capacitance_f)
    eq10 = np.sqrt((i_tot * z) ** 2 + (buf.en_white_v ** 2) * (1 + buf.fnc_hz / ff))
    sim_f = np.real(sp["onoise_spectrum"])
    band = (ff >= 1) & (ff <= 1e3)
    dev = float(np.max(np.abs(sim_f[band] / eq10[band] - 1)) * 100)
    res.figures["force_noise"] = {
        "at_1hz_m_per_rthz": float(_at(ff, sim_f, 1.0).real) / d.force.sensitivity_v_per_m,
        "at_100hz_m_per_rthz": float(_at(ff, sim_f, 100.0).real) / d.force.sensitivity_v_per_m,
        "current_noise_a_per_rthz": i_tot}
    paper_1hz = 2e-15 / (d.force.capacitance_f * 2 * math.pi) / d.force.sensitivity_v_per_m
    add(Check("noise", "force path at 1 Hz / Eq. 10 with the paper's 2 fA/√Hz (OPA606)",
              res.figures["force_noise"]["at_1hz_m_per_rthz"] / paper_1hz, 1.0, "×", "info",
              reference=paper_1hz,
              why="here the 100 MΩ bias resistor's own 12.9 fA/√Hz dominates the buffer's "
                  "0.8 fA/√Hz (FACTS.md); still 3 orders below the strain path"))
    add(Check("noise", "force path vs Eq. 10 (i_n of buffer and bias resistor into C, plus e_n), 1 Hz–1 kHz",
              dev, 5.0, "%", why="the buffer's i_n 0.8 fA/√Hz and R1's 12.9 fA/√Hz into 30 nF"))
    # closed loop: displacement noise
    plots = sim.run(loop_bench(out, d, analyses=[f".noise v(PD) VREF dec 20 {fmin:g} {fmax:g} 1"]))
    sp = next(v for v in plots.values() if "onoise_spectrum" in v)
    tot = next(v for v in plots.values() if "onoise_total" in v)
    fn = np.real(sp["frequency"])
    dens = np.real(sp["onoise_spectrum"]) * um
    sigma = float(np.real(tot["onoise_total"][0])) * um
    contrib = {}
    for k, val in tot.items():
        if k.startswith("onoise_total_") and not k.endswith(("_thermal", "_1overf")):
            ref = _ref_of(k[len("onoise_total_"):])
            contrib[ref] = contrib.get(ref, 0.0) + (float(np.real(val[0])) * um) ** 2
    contrib = {k: math.sqrt(v) for k, v in sorted(contrib.items(), key=lambda kv: -kv[1])}
    formula = white * math.sqrt(3.14 * d.fc_hz)
    first_order = white * math.sqrt(math.pi / 2 * d.fc_hz)
    res.figures["closed_loop_noise"] = {
        "band_hz": [fmin, fmax], "sigma_m": sigma, "six_sigma_pp_m": 6 * sigma,
        "formula_sigma_m": formula, "formula_with_paper_20pm_m": 20e-12 * math.sqrt(3.14 * d.fc_hz),
        "first_order_noise_bandwidth_sigma_m": first_order,
        "density_at_1hz_m_per_rthz": float(_at(fn, dens, 1.0).real),
        "density_at_100hz_m_per_rthz": float(_at(fn, dens, 100.0).real),
        "contributions_rms_m": dict(list(contrib.items())[:12]),
    }
    # the same σ from the part figures (budget.py) through the python-control loop
    # as built: each board source is a disturbance at POS, d = −C·G_d/(1 + C·P)·n
    from .budget import pos_noise_densities, rms_of_psd
    a_b, est = ideal.as_built(syn.realized)
    fg = np.logspace(math.log10(fmin), math.log10(fmax), 4000)
    c_tf = a_b / control.tf("s")
    t_d = np.abs(ideal.response(c_tf * ideal.plant_displacement(d)
                                / (1 + c_tf * ideal.position_estimate(d, **est)), fg))
    psd = sum(v ** 2 for v in pos_noise_densities(syn, fg).values()) * t_d ** 2
    sigma_pc = rms_of_psd(fg, psd)
    res.figures["closed_loop_noise"]["python_control_sigma_m"] = sigma_pc
    add(Check("noise", "closed-loop σ: ngspice .noise vs part figures × python-control loop",
              abs(sigma / sigma_pc - 1) * 100, 5.0, "%", reference=sigma_pc,
              why=f"ngspice {sigma * 1e12:.4g} pm, python-control {sigma_pc * 1e12:.4g} pm; the "
                  "summing stage and integrator noise (< 1 pm) are left out of the latter"))
    add(Check("paper", f"closed-loop 6σ position noise {fmin:g} Hz–{fmax:g} Hz (Eq. 29: 0.67 nm)",
              6 * sigma * 1e9, 0.67, "nm p-p", "info", reference=0.67,
              why="σ from ngspice .noise at the displacement, 1/f noise and the force path "
                  "included; the paper's 0.67 nm is Eq. 29 at f_c = 10 Hz"))
    add(Check("noise", "closed-loop σ / paper formula N_d·√(3.14 f_c) with this N_d",
              sigma / formula, 1.0, "×", "info", reference=formula,
              why="the formula ignores 1/f noise and the force path, and 3.14·f_c is twice a "
                  "first-order low-pass's noise bandwidth (π/2)·f_c"))
    add(Check("noise", "closed-loop σ / N_d·√((π/2)·f_c) (white strain noise through F_L)",
              sigma / first_order, 1.0, "×", "info", reference=first_order,
              why="above 1: the 1/f noise of the strain path and the force path's share"))
    plots = sim.run(loop_bench(out, d, analyses=[f".noise v(POS) VREF dec 20 {fmin:g} {fmax:g} 1"]))
    tot_pos = next(v for v in plots.values() if "onoise_total" in v)
    sigma_pos = float(np.real(tot_pos["onoise_total"][0])) * d.plant.dc_gain_m_per_v
    res.figures["closed_loop_noise"]["pos_sigma_m"] = sigma_pos
    add(Check("noise", "closed-loop σ at POS / σ at the displacement", sigma_pos / sigma, 1.0,
              "×", "info", why="the loop holds the estimate POS at REF, so within its "
                               "bandwidth the sensor noise moves the stage, not POS"))
    # cross-check: .noise of gauge 1 / its density == .ac transfer == python-control
    spec_g1 = np.real(sp["onoise_rgauge1"]) * um
    deck = loop_bench(out, d, ref="DC 0", analyses=[f".ac dec 20 {fmin:g} {fmax:g}"])
    deck = deck.replace("RGAUGE1 SGP Pg1", "VXG1 Pg1x Pg1 DC 0 AC 1\nRGAUGE1 SGP Pg1x")
    fa, va = sim.ac(deck)
    h_ac = np.abs(va["pd"]) * um                    # m per volt in series with gauge 1
    h_noise = spec_g1 / math.sqrt(KT4 * d.strain.gauge_ohm)
    a_b, est = ideal.as_built(syn.realized)
    c = ideal.filters(est["fc_hz"])[0]
    loop_c = a_b / control.tf("s")
    p = ideal.position_estimate(d, **est)
    gd = ideal.plant_displacement(d)
    h_pc_tf = 0.5 * d.strain.amp_gain * est["g_l"] * c * loop_c * gd / (1 + loop_c * p)
    h_pc = np.abs(ideal.response(h_pc_tf, fa))
    band = (fa >= 0.1) & (fa <= 1e4)
    e1 = float(np.max(np.abs(h_noise[band] / h_ac[band] - 1)) * 100)
    e2 = float(np.max(np.abs(h_ac[band] / h_pc[band] - 1)) * 100)
    add(Check("noise", "gauge-1 transfer to displacement: .noise vs .ac, 0.1 Hz–10 kHz", e1, 1.0,
              "%", why="the same linear circuit two ways: only numerics may differ"))
    add(Check("noise", "gauge-1 transfer to displacement: .ac vs python-control", e2, 3.0, "%",
              why="python-control with the realized values; the op-amps' finite gain and "
                  "bandwidth remain"))


# --------------------------------------------------------------------------
def verify(build_dir, progress=None):
    """Run every check on a build folder; write verify.json; return the result."""
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    syn = _load(build_dir)
    sim = _Sim()
    res = VerifyResult()
    steps = (("AC stages", _stage_checks), ("closed loop", _loop_checks),
             ("transient", _transient_checks), ("noise", _noise_checks))
    for i, (name, fn) in enumerate(steps, 1):
        say(f"[{i}/{len(steps)}] {name} ...")
        t = time.perf_counter()
        try:
            fn(sim, Path(build_dir), syn, res)
        except SimulationError:
            raise
        except (StopIteration, KeyError, IndexError) as exc:
            raise SimulationError(f"{name}: ngspice gave no usable result ({type(exc).__name__}: "
                                  f"{exc})") from None
        say(f"      {name} done in {time.perf_counter() - t:.1f} s")
    total = time.perf_counter() - t0
    res.timing = {"total_s": total, "ngspice_s": sim.seconds, "runs": sim.runs}
    record = {"design": str(Path(build_dir) / DESIGN_FILE), "passed": res.passed,
              "checks": [c.as_dict() for c in res.checks], "figures": res.figures,
              "timing": res.timing}
    write_atomic(build_dir, {VERIFY_FILE: json.dumps(record, indent=2, ensure_ascii=False,
                                                        default=_jsonable) + "\n"})
    return res


def _jsonable(o):
    a = np.asarray(o)
    return float(np.real(a)) if a.ndim == 0 else np.real(a).tolist()


def table(res):
    """The verification table as text."""
    rows = [f"{'group':<12} {'check':<74} {'value':>12} {'limit':>12}  status"]
    for c in res.checks:
        st = c.as_dict()["status"]
        op = {"max": "≤", "min": "≥", "info": "~"}[c.kind]
        unit = f" {c.unit}" if c.unit else ""
        rows.append(f"{c.group:<12} {c.name[:74]:<74} {c.value:>12.4g} {op}{c.limit:>10.4g}{unit:<8} {st}")
    return "\n".join(rows)
