"""circuitgen report: one self-contained HTML design report of a build folder.

``report(DIR)`` writes ``DIR/report.html`` (every plot embedded as a base64
PNG data URI, the schematic as inline SVG, no network needed) and the plots
as ``DIR/report/*.png``. It shows, for the board of DIR:

* each stage's Bode plot, ngspice against the ideal transfer function
  (integrator α/s, bridge amplifier gain, strain path g_L·F_L, force path
  g_H·F_H);
* the open- and closed-loop frequency responses to displacement and to the
  force-sensor voltage (paper Fig. 12);
* the root locus over α with the design's α and the optimum marked (Fig. 13);
* the noise densities of the strain path, the force path and the closed-loop
  position with its cumulative RMS (Fig. 5, Eqs. 28–29) and the per-component
  contributions;
* the 130 Hz, 600 nm p-p triangle, open against closed loop (Fig. 15);
* the schematic, the BOM and the verification table;
* the paper's results beside this design's, each with its source.

The design's figures in the tables are read from ``DIR/verify.json``, so the report and the verification agree; the plots
come from ``DIR/results.npz`` (one simulation, :func:`circuitgen.sim.simulate`):
the report runs no ngspice.
matplotlib is imported only when a report is made.
"""

import base64
import csv
import html
import io
import json
import math
import re
import time
from pathlib import Path

import control
import numpy as np

from circuitgen import __version__
from circuitgen.analysis.response import triangle_segments
from circuitgen.core.errors import BuildFolderError, ReportIncomplete
from circuitgen.emit.schematic import sheet as schematic_sheet
from circuitgen.io.folder import (BOM_FILE, MONTECARLO_FILE, REPORT_DIR, REPORT_FILE, RESULTS_FILE,
                                  VERIFY_FILE,
                                  write_build)
from circuitgen.io.readback import design_circuit, read_build
from circuitgen.model import ideal
from circuitgen.sim.actuator import SINE_HZ, SINE_PERIODS
from circuitgen.sim.results import Results
from circuitgen.sim.verification_decks import TRI_HZ
from circuitgen.verify.nonlinear import NONLINEAR_PAPER
from circuitgen.verify.paper import PAPER

__all__ = ["report", "REPORT_FILE", "REPORT_DIR", "FIGURES", "OPTIONAL_FIGURES", "comparison_rows",
           "fmt", "montecarlo_section"]


#: Every figure of the report: id of its <img> (also the PNG's file name) and caption.
FIGURES = {
    "stage-integrator": "Integrator C(s) = α/s: DRIVE/(REF − POS)",
    "stage-bridge": "Bridge amplifier: V(SG)/(V(SGP) − V(SGN))",
    "stage-strain": "Strain path: POS/(V(SGP) − V(SGN)) = A_v g_L F_L",
    "stage-force": "Force path: POS/V(FSENSE) = g_H F_H",
    "loop-response": "Open- and closed-loop responses to displacement and force-sensor voltage (cf. Fig. 12)",
    "root-locus": "Root locus of the closed-loop poles over α (cf. Fig. 13)",
    "noise": "Noise densities and cumulative RMS of the closed-loop position (cf. Fig. 5, Eqs. 28–29)",
    "triangle": "130 Hz, 600 nm p-p triangle: open against closed loop (cf. Fig. 15)",
}
#: figures drawn only when the design has [plant.hysteresis] or [plant.creep]
OPTIONAL_FIGURES = {
    "hysteresis": "10 Hz sine to 150 V p-p: displacement against input, open and closed "
                  "loop (cf. Fig. 16)",
    "creep": "196 V step held 50 s: open against closed loop (cf. Fig. 17)",
}
_OPTIONAL = tuple(OPTIONAL_FIGURES)

_AC = ".ac dec 40 0.01 100k"
_FMT_DIGITS = 4


def fmt(x, digits=_FMT_DIGITS):
    """A number as the report prints it: ``digits`` significant digits."""
    if x is None or not math.isfinite(float(x)):
        return "–"
    return f"{float(x):.{digits}g}"


# --------------------------------------------------------------------------
# the paper-vs-design table

_COMPARE = (
    ("resonance_hz", "open-loop resonance", "Hz", 1.0, "ngspice .ac, loop bench"),
    ("damping_db", "damping of the resonance", "dB", 1.0,
     "ngspice .ac, loop bench; open-loop peak over closed-loop peak"),
    ("bandwidth_hz", "closed-loop −3 dB bandwidth", "Hz", 1.0, "ngspice .ac, loop bench"),
    ("damping_ratio", "smallest closed-loop damping ratio", "", 1.0,
     "least-damped pole pair fitted to the ngspice closed loop"),
    ("sigma_m", "closed-loop position noise σ", "nm RMS", 1e9,
     "ngspice .noise at the displacement over the [spec] noise band"),
    ("noise_pp_m", "closed-loop position noise 6σ", "nm p-p", 1e9,
     "ngspice .noise at the displacement over the [spec] noise band"),
    ("tri_ol_pp_m", "triangle deviation, open loop", "nm p-p", 1e9, "ngspice .tran, loop bench"),
    ("tri_ol_rms_m", "triangle deviation, open loop", "nm RMS", 1e9, "ngspice .tran, loop bench"),
    ("tri_cl_pp_m", "triangle deviation, closed loop", "nm p-p", 1e9, "ngspice .tran, loop bench"),
    ("tri_cl_rms_m", "triangle deviation, closed loop", "nm RMS", 1e9, "ngspice .tran, loop bench"),
)


def check_by_id(vj, check_id):
    """The check of verify.json with this id (KeyError if absent)."""
    for c in vj["checks"]:
        if c["id"] == check_id:
            return c
    raise KeyError(check_id)


def comparison_rows(vj):
    """Rows of the paper-vs-design table from a verify.json record: the
    ``paper.<key>`` checks (SI) scaled to the printed unit.

    Each row: dict with key, quantity, unit, scale (SI → printed unit),
    paper (printed unit), paper_source, design (SI, straight from
    verify.json), design_source and path (the check id).
    """
    out = []
    for key, q, unit, scale, dsrc in _COMPARE:
        c = check_by_id(vj, f"paper.{key}")
        pv, psrc = PAPER[key]
        out.append({"key": key, "quantity": q, "unit": unit, "scale": scale,
                    "paper": pv * scale, "paper_source": psrc, "design": float(c["value"]),
                    "design_source": dsrc + f" (verify.json check {c['id']})", "path": c["id"]})
    for c in vj["checks"]:
        key = c["id"].removeprefix("paper.")
        if key in NONLINEAR_PAPER:
            out.append({"key": key, "quantity": c["name"], "unit": "%", "scale": 1.0,
                        "paper": NONLINEAR_PAPER[key][0], "paper_source": NONLINEAR_PAPER[key][1],
                        "design": float(c["value"]), "path": c["id"],
                        "design_source": f"ngspice .tran, nonlinear plant (verify.json check "
                                         f"{c['id']})"})
    c = check_by_id(vj, "stages.alpha")
    out.insert(3, {"key": "alpha", "quantity": "integrator gain α", "unit": "1/s", "scale": 1.0,
                   "paper": 7700.0, "paper_source": "Fig. 13, §6", "design": float(c["value"]),
                   "design_source": "ngspice .ac, |DRIVE/(REF−POS)|·ω over 1 Hz–1 kHz "
                                    f"(verify.json check {c['id']})", "path": c["id"]})
    return out


# --------------------------------------------------------------------------
# plotting helpers (matplotlib imported here only)

def _figure(nrows=1, ncols=1, size=(8.0, 4.5), **kw):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    # fixed margins: a layout engine would draw every figure twice
    fig = Figure(figsize=size, dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    w, h = size
    fig.subplots_adjust(left=0.75 / w, right=1 - 0.25 / w, bottom=0.55 / h, top=1 - 0.45 / h,
                        wspace=1.1 / (w / ncols), hspace=0.6 / (h / nrows))
    return fig, axes


_FIGS = {}


def _png_of(key):
    return _png(_FIGS[key])


def render_pngs(figs):
    """{figure id: PNG bytes}, drawn two at a time in forked processes when
    the machine has two cores and this process no other thread (a fork
    inherits the figures; nothing is pickled but the PNGs)."""
    import multiprocessing
    import os
    import threading
    keys = list(figs)
    jobs = min(2, os.cpu_count() or 1)
    if (jobs > 1 and len(keys) > 1 and threading.active_count() == 1
            and "fork" in multiprocessing.get_all_start_methods()):
        _FIGS.update(figs)
        try:
            with multiprocessing.get_context("fork").Pool(jobs) as pool:
                return dict(zip(keys, pool.map(_png_of, keys, chunksize=1)))
        finally:
            _FIGS.clear()
    return {k: _png(f) for k, f in figs.items()}


def _plain_ticks(fig):
    """Log axes labelled 1, 10, 100, 1k … (engineering prefixes) instead of
    mathtext powers of ten: as readable, and the PNG draws twice as fast."""
    from matplotlib.ticker import EngFormatter, NullFormatter
    for ax in fig.axes:
        for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
            if scale == "log":
                axis.set_major_formatter(EngFormatter(sep=""))
                axis.set_minor_formatter(NullFormatter())


def _png(fig):
    _plain_ticks(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()


def _ph(x):
    return np.degrees(np.unwrap(np.angle(x)))


def _bode(title, f, pairs, mag_label, note=None):
    """Magnitude (dB) and phase (°) of (label, response, style) pairs."""
    fig, ax = _figure(2, 1, size=(7.5, 5.2), sharex=True)
    am, ap = ax[0, 0], ax[1, 0]
    for label, h, style in pairs:
        am.semilogx(f, ideal.db(h), style, label=label, lw=1.6 if style == "-" else 1.3)
        ap.semilogx(f, _ph(h), style, label=label, lw=1.6 if style == "-" else 1.3)
    am.set_ylabel(mag_label)
    ap.set_ylabel("phase (°)")
    ap.set_xlabel("frequency (Hz)")
    am.set_title(title, fontsize=11)
    for a in (am, ap):
        a.grid(True, which="both", alpha=0.3)
    am.legend(fontsize=8)
    if note:
        ap.text(0.01, 0.03, note, transform=ap.transAxes, fontsize=8, va="bottom")
    return fig


# --------------------------------------------------------------------------
# the figures

def _stages(res, board):
    d, r = board.design, board.realized
    f, h_int = res.response("integrator")
    fs, h_br = res.response("bridge_amp")
    _, h_st = res.response("strain_path_bridge")
    ff, h_fo = res.response("force_path_fsense")
    fl, fh = ideal.filters(r["fc"]["realized"])
    s = control.tf("s")
    a = r["alpha"]["realized"]
    g_l = r["g_l"]["realized"] * d.strain.amp_gain
    figs = {}
    figs["stage-integrator"] = _bode(
        FIGURES["stage-integrator"], f,
        [("ngspice", h_int, "-"), (f"ideal α/s, α = {a:.5g} 1/s (its R and C)",
                                   ideal.response(a / s, f), "--")],
        "|H| (dB, V/V)")
    figs["stage-bridge"] = _bode(
        FIGURES["stage-bridge"], fs,
        [("ngspice", h_br, "-"),
         (f"ideal 1 + K/RG = {r['bridge_gain']['realized']:.5g}",
          np.full(len(fs), r["bridge_gain"]["realized"], complex), "--")],
        "|H| (dB, V/V)", note=f"designed A_v = {d.strain.amp_gain:g}")
    figs["stage-strain"] = _bode(
        FIGURES["stage-strain"], fs,
        [("ngspice", h_st, "-"),
         (f"ideal A_v g_L F_L, f_c = {r['fc']['realized']:.4g} Hz", ideal.response(g_l * fl, fs),
          "--")],
        "|H| (dB, V/V)")
    figs["stage-force"] = _bode(
        FIGURES["stage-force"], ff,
        [("ngspice", h_fo, "-"),
         (f"ideal g_H F_H, f_c = {r['fc']['realized']:.4g} Hz",
          ideal.response(r["g_h"]["realized"] * fh, ff), "--")],
        "|H| (dB, V/V)")
    return figs


def _loop_response(res, board):
    d = board.design
    f, cl_d = res.response("loop_closed")
    _, ol_d = res.response("loop_open")
    _, cl_f = res.response("loop_closed_force")
    _, ol_f = res.response("loop_open_force")
    a_b, est = ideal.as_built(board.realized)
    c = a_b / control.tf("s")
    p = ideal.position_estimate(d, **est)
    gf = ideal.plant_force(d, high_pass=False)
    i_cl_d = ideal.response(ideal.closed_loop(d, a_b, **est)[0], f) * 1e6
    i_cl_f = ideal.response(control.minreal(c * gf / (1 + c * p), verbose=False), f)
    resp = {"d": (ol_d * 1e6, cl_d * 1e6, i_cl_d), "f": (ol_f, cl_f, i_cl_f)}
    fig, ax = _figure(2, 2, size=(11.0, 6.5), sharex=True)
    for j, (key, ylab, ttl) in enumerate((
            ("d", "|d/V| (dB re 1 µm/V)", "to displacement"),
            ("f", "|V_f/V| (dB, V/V)", "to force-sensor voltage"))):
        ol, cl, icl = resp[key]
        am, ap = ax[0, j], ax[1, j]
        for h, lab, st in ((ol, "open loop, ngspice (DRIVE →)", "--"),
                           (cl, "closed loop, ngspice (REF →)", "-"),
                           (icl, "closed loop, python-control", ":")):
            am.semilogx(f, ideal.db(h), st, label=lab, lw=1.5)
            ap.semilogx(f, _ph(h), st, label=lab, lw=1.5)
        am.set_title(f"{'ab'[j]}) {ttl}", fontsize=11)
        am.set_ylabel(ylab)
        ap.set_ylabel("phase (°)")
        ap.set_xlabel("frequency (Hz)")
        for a in (am, ap):
            a.grid(True, which="both", alpha=0.3)
        am.legend(fontsize=8, loc="lower left")
    return {"loop-response": fig}


def _root_locus(syn, alpha_opt):
    d = syn.design
    a_design = d.alpha
    a_opt, z_opt = alpha_opt
    lo = min(a_design, a_opt) / 30
    hi = max(a_design, a_opt) * 30
    grid = np.logspace(math.log10(lo), math.log10(hi), 300)
    L1 = ideal.loop(d, 1.0)
    num, den = L1.num[0][0], L1.den[0][0]

    def poles(a):
        n = np.zeros(max(len(num), len(den)))
        n[-len(num):] = num
        dd = np.zeros_like(n)
        dd[-len(den):] = den
        return np.roots(dd + a * n)

    branch = np.array([np.sort_complex(poles(a)) for a in grid])
    wp = 2 * math.pi * d.plant.resonance_hz
    fig, ax = _figure(1, 1, size=(7.5, 6.0))
    a = ax[0, 0]
    pts = branch.ravel()
    a.plot(pts.real, pts.imag, ".", ms=2, color="0.45", label=f"poles, α = {lo:.3g}…{hi:.3g} 1/s")
    ol = poles(0.0)
    zs = np.roots(num)
    a.plot(ol.real, ol.imag, "x", ms=9, mew=2, color="k", label="open-loop poles (α = 0)")
    a.plot(zs.real, zs.imag, "o", ms=8, mfc="none", mew=1.5, color="k", label="loop zeros")
    pd_ = poles(a_design)
    po = poles(a_opt)
    z_d = ideal.min_damping(d, a_design)
    a.plot(pd_.real, pd_.imag, "s", ms=8, color="tab:red",
           label=f"design α = {a_design:g} 1/s (ζ_min = {z_d:.3f})")
    a.plot(po.real, po.imag, "*", ms=13, color="tab:green",
           label=f"optimum α = {a_opt:.4g} 1/s (ζ_min = {z_opt:.3f})")
    r = 1.25 * float(np.max(np.abs(po[po.imag > 0]))) if np.any(po.imag > 0) else wp
    th = math.acos(min(max(z_opt, 0.0), 1.0))
    for sgn in (1, -1):
        a.plot([0, -r * math.cos(th)], [0, sgn * r * math.sin(th)], ":", color="tab:green", lw=1)
    a.axvline(0, color="k", lw=0.6)
    a.axhline(0, color="k", lw=0.6)
    a.set_xlim(-1.6 * wp, 0.15 * wp)
    a.set_ylim(-0.1 * wp, 1.6 * wp)
    a.set_xlabel("real (rad/s)")
    a.set_ylabel("imaginary (rad/s)")
    a.set_title(FIGURES["root-locus"], fontsize=10)
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8, loc="upper left")
    a.text(0.99, 0.01, "upper half plane; the HV amplifier pole (22 kHz) is off the chart",
           transform=a.transAxes, ha="right", va="bottom", fontsize=7)
    return {"root-locus": fig}


def _noise(res, board, vj):
    f, strain = res.spectra["strain"].f, res.spectra["strain"].density
    force = np.interp(np.log(f), np.log(res.spectra["force"].f), res.spectra["force"].density)
    fn, pos = res.spectra["position"].f, res.spectra["position"].density
    fl, fh = ideal.filters(board.realized["fc"]["realized"])
    gfl, gfh = np.abs(ideal.response(fl, f)), np.abs(ideal.response(fh, f))
    cum = np.sqrt(np.concatenate([[0.0], np.cumsum(np.diff(fn) * (pos[1:] ** 2 + pos[:-1] ** 2) / 2)]))
    nz = vj["figures"]["closed_loop_noise"]
    fig, ax = _figure(2, 1, size=(8.0, 7.0), sharex=True)
    a, b = ax[0, 0], ax[1, 0]
    a.loglog(f, strain * 1e12, label="strain path (bridge + in-amp), referred to displacement")
    a.loglog(f, force * 1e12, label="force path (sensor + buffer), referred to displacement")
    a.loglog(f, strain * gfl * 1e12, "--", lw=1, label="strain path × |F_L|")
    a.loglog(f, force * gfh * 1e12, "--", lw=1, label="force path × |F_H|")
    a.loglog(fn, pos * 1e12, "k", lw=2, label="closed-loop position (ngspice .noise at d)")
    a.set_ylabel("density (pm/√Hz)")
    a.set_title(FIGURES["noise"], fontsize=10)
    a.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=7.5, loc="lower left")
    b.semilogx(fn, cum * 1e9, "k", lw=2, label="cumulative RMS of the closed-loop position")
    b.axhline(nz["sigma_m"] * 1e9, color="tab:red", ls="--", lw=1,
              label=f"σ = {nz['sigma_m'] * 1e9:.3g} nm (ngspice total; 6σ = "
                    f"{nz['six_sigma_pp_m'] * 1e9:.3g} nm p-p)")
    b.axhline(nz["formula_sigma_m"] * 1e9, color="tab:blue", ls=":", lw=1.2,
              label=f"Eq. 29 N_d·√(3.14 f_c) with this N_d: {nz['formula_sigma_m'] * 1e9:.3g} nm")
    b.axhline(0.11, color="tab:green", ls="-.", lw=1, label="paper Eq. 29: 0.11 nm")
    b.set_xlabel("frequency (Hz)")
    b.set_ylabel("RMS from 0.1 Hz (nm)")
    b.grid(True, which="both", alpha=0.3)
    b.legend(fontsize=7.5, loc="upper left")
    return {"noise": fig}


def _nonlinear(res, vj):
    """The Fig. 16 and Fig. 17 counterparts, when verify ran them."""
    figs = {}
    nl = vj["figures"].get("nonlinear", {})
    if "nonlinear_hysteresis_open" in res.traces:
        fig, ax = _figure(1, 2, size=(10.0, 4.2))
        for j, tag in enumerate(("open", "closed")):
            tr = res.traces.get(f"nonlinear_hysteresis_{tag}")
            if tr is None:
                continue
            sel = tr.t >= (SINE_PERIODS - 1) / SINE_HZ
            a = ax[0, j]
            a.plot(tr["u"][sel], tr["d"][sel] * 1e6, "-")
            a.set_xlabel("DRIVE (V)" if tag == "open" else "REF (V)")
            a.set_ylabel("displacement (µm)")
            key = f"hysteresis_{'ol' if tag == 'open' else 'cl'}_pct"
            a.set_title(f"{'ab'[j]}) {tag} loop: {nl.get(key, float('nan')):.3g} % hysteresis",
                        fontsize=10)
            a.grid(True, alpha=0.3)
        fig.suptitle(OPTIONAL_FIGURES["hysteresis"], fontsize=11)
        figs["hysteresis"] = fig
    if "nonlinear_creep_open" in res.traces:
        fig, ax = _figure(1, 1, size=(8.0, 4.2))
        a = ax[0, 0]
        for tag, st in (("open", "--"), ("closed", "-")):
            tr = res.traces.get(f"nonlinear_creep_{tag}")
            if tr is not None:
                key = f"creep_{'ol' if tag == 'open' else 'cl'}_pct"
                a.plot(tr.t, tr["d"] * 1e6, st,
                       label=f"{tag} loop: {nl.get(key, float('nan')):.3g} % drift")
        a.set_xlabel("time (s)")
        a.set_ylabel("displacement (µm)")
        a.legend(fontsize=8)
        a.grid(True, alpha=0.3)
        fig.suptitle(OPTIONAL_FIGURES["creep"], fontsize=11)
        figs["creep"] = fig
    return figs


def _triangle(res, board, vj):
    per = 1 / TRI_HZ
    traces = {}
    for tag in ("open", "closed"):
        tr = res.traces[f"triangle_{tag}"]
        lag = vj["figures"]["triangle_130hz_600nm"][tag]["lag_s"]
        traces[tag] = (tr.t, tr["d"], triangle_segments(tr.t, tr["d"], per, lag))
    tri = vj["figures"]["triangle_130hz_600nm"]
    fig, ax = _figure(1, 3, size=(12.0, 4.2))
    a = ax[0, 0]
    for tag, st in (("open", "--"), ("closed", "-")):
        t, x, _ = traces[tag]
        sel = t >= t[-1] - 2 * per
        a.plot((t[sel] - t[-1] + 2 * per) * 1e3, x[sel] * 1e9, st, label=f"{tag} loop")
    a.set_xlabel("time (ms, last two periods)")
    a.set_ylabel("displacement (nm)")
    a.set_title("a) response", fontsize=10)
    a.legend(fontsize=8)
    a.grid(True, alpha=0.3)
    for j, tag in ((1, "open"), (2, "closed")):
        b = ax[0, j]
        t, x, segs = traces[tag]
        for k, (ts, r) in enumerate(segs):
            b.plot((ts - ts[0]) / (per / 2) * 100 + 5, r * 1e9, label=("rising", "falling")[k])
        b.set_xlabel("% of the half period")
        b.set_ylabel("deviation from linear (nm)")
        b.set_title(f"{'bc'[j - 1]}) {tag} loop: {tri[tag]['pp_m'] * 1e9:.3g} nm p-p, "
                    f"{tri[tag]['rms_m'] * 1e9:.3g} nm RMS", fontsize=10)
        b.grid(True, alpha=0.3)
        b.legend(fontsize=8)
    fig.suptitle(FIGURES["triangle"], fontsize=11)
    return {"triangle": fig}


# --------------------------------------------------------------------------
# HTML

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;margin:0 auto;
max-width:1200px;padding:1em 2em;color:#222;line-height:1.4}
h1{font-size:1.6em;border-bottom:2px solid #444}h2{font-size:1.25em;margin-top:2em;
border-bottom:1px solid #bbb}table{border-collapse:collapse;margin:0.5em 0 1em;font-size:0.85em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:left;vertical-align:top}
th{background:#eee}td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
.PASS{color:#060;font-weight:bold}.FAIL{color:#b00;font-weight:bold}.INFO{color:#555}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:0.85em;color:#444}.grid{display:grid;grid-template-columns:1fr 1fr;gap:1em}
.schematic{border:1px solid #ddd;overflow:auto;background:#fff}.schematic svg{width:100%;height:auto}
.note{font-size:0.85em;color:#444}code{background:#f4f4f4;padding:0 3px}
.failed{border:2px solid #b00;background:#fee;color:#b00;padding:0.5em 1em;font-weight:bold}
"""


def _e(x):
    return html.escape(str(x), quote=True)


def _img(fid, png):
    b64 = base64.b64encode(png).decode("ascii")
    cap = FIGURES.get(fid) or OPTIONAL_FIGURES[fid]
    return (f'<figure><img id="fig-{fid}" alt="{_e(cap)}" src="data:image/png;base64,{b64}">'
            f'<figcaption>{_e(cap)} (<code>{REPORT_DIR}/{fid}.png</code>)</figcaption></figure>')


def _table(headers, rows, attrs=""):
    h = "".join(f"<th>{_e(c)}</th>" for c in headers)
    body = []
    for r in rows:
        body.append("<tr>" + "".join(c if c.startswith("<td") else f"<td>{_e(c)}</td>" for c in r)
                    + "</tr>")
    return f"<table{attrs}><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _num(x, cls="num", extra=""):
    return f'<td class="{cls}"{extra}>{_e(fmt(x))}</td>'


def _comparison_html(vj):
    rows = []
    for r in comparison_rows(vj):
        ratio = r["design"] * r["scale"] / r["paper"] if r["paper"] else float("nan")
        rows.append([
            r["quantity"], r["unit"],
            _num(r["paper"], "num paper", f' data-key="{_e(r["key"])}"'),
            r["paper_source"],
            _num(r["design"] * r["scale"], "num design",
                 f' data-key="{_e(r["key"])}" data-path="{_e(r["path"])}"'
                 f' data-scale="{r["scale"]:g}"'),
            r["design_source"],
            _num(ratio),
        ])
    return _table(["quantity", "unit", "paper", "paper source", "this design", "source",
                   "design / paper"], rows, ' id="paper-vs-design"')


def _verify_html(vj):
    rows = []
    for c in vj["checks"]:
        op = {"max": "≤", "min": "≥", "info": "~"}.get(c["kind"], "")
        lim = c["limit"]
        if c["kind"] == "info" and c.get("reference") is not None:
            lim = c["reference"]          # an information row: the figure it is compared with
        rows.append([c["group"], c["name"], _num(c["value"]),
                     f'<td class="num">{_e(op)} {_e(fmt(lim))}</td>', c["unit"],
                     f'<td class="{_e(c["status"])}">{_e(c["status"])}</td>', c.get("why", "")])
    return _table(["group", "check", "value", "limit (info: reference)", "unit", "status", "why"], rows,
                  ' id="verification"')


def _contrib_html(vj, syn):
    nz = vj["figures"]["closed_loop_noise"]
    sigma = nz["sigma_m"]
    comps = {c.ref: c for c in syn.circuit.components}
    rows = []
    for ref, v in nz["contributions_rms_m"].items():
        c = comps.get(ref)
        if c is not None:
            what = c.label + f" ({c.stage}: {c.role})"
        elif ref.startswith("RGAUGE"):
            what = f"strain gauge {ref[-1]} (350 Ω, off board, sensor noise)"
        else:
            what = "testbench"
        rows.append([ref, what, _num(v * 1e12), _num(100 * (v / sigma) ** 2)])
    return _table(["device", "what", "RMS at d (pm)", "share of σ² (%)"], rows,
                  ' id="noise-contributions"')


def _failed_html(section_id, what, exc, failed):
    """A section that could not be made: said in red on the page, and
    recorded in ``failed`` (section id -> reason) for :func:`report`."""
    why = f"{type(exc).__name__}: {exc}"
    failed[section_id] = why
    return f'<div class="failed" id="{_e(section_id)}">FAILED: {_e(what)}: {_e(why)}</div>'


def _bom_html(build_dir, failed):
    p = Path(build_dir) / BOM_FILE
    if not p.exists():
        return _failed_html("bom", "no bill of materials",
                            FileNotFoundError(f"{BOM_FILE} not in the build folder"), failed)
    with open(p, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    return _table(rows[0], rows[1:], ' id="bom"')


def _schematic_html(syn, failed):
    try:
        svg = schematic_sheet.render_svgs(syn)["schematic.svg"]
    except Exception as exc:   # the rest of the report is still worth writing, flagged
        return _failed_html("schematic", "the schematic did not draw", exc, failed)
    svg = re.sub(r"<\?xml[^>]*\?>\s*", "", svg)
    svg = re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", svg)  # inline SVG needs no namespace URIs
    svg = re.sub(r'(<svg[^>]*?)\s+height="[^"]*"', r"\1", svg, count=1)
    svg = re.sub(r'(<svg[^>]*?)\s+width="[^"]*"', r"\1", svg, count=1)
    return f'<div class="schematic" id="schematic">{svg}</div>'


def _design_html(syn, rec):
    d = syn.design
    rows = []
    for key, label in (("alpha", "α"), ("fc", "f_c"), ("g_h", "g_H"), ("g_l", "g_L"),
                       ("bridge_gain", "bridge gain"), ("f_hp", "f_hp of the force sensor")):
        v = syn.realized[key]
        rows.append([label, _num(v["requested"]), _num(v["realized"]), v["unit"],
                     _num(v["error_pct"])])
    p = d.plant
    plant = (f"plant: resonance {p.resonance_hz:g} Hz, zero {p.zero_hz:g} Hz, damping ratio "
             f"{p.damping_ratio:g}, {p.dc_gain_m_per_v * 1e6:g} µm/V at DRIVE, HV amplifier "
             f"gain {p.hv_gain:g} and {p.hv_bandwidth_hz:g} Hz")
    return (_table(["quantity", "requested", "realized", "unit", "error (%)"], rows,
                   ' id="realized"') + f'<p class="note">{_e(plant)}; α from '
            f'{_e(rec.get("alpha_source", ""))}</p>')


def _html(build_dir, syn, vj, rec, pngs, opt, failed):
    d = syn.design
    # the schematic of the board as designed (an edited netlist's parts are
    # in the verification's netlist rows)
    from types import SimpleNamespace
    schematic_html = _schematic_html(
        SimpleNamespace(circuit=design_circuit(rec["components"]), design=syn.design), failed)
    bom_html = _bom_html(build_dir, failed)
    banner = "".join(f'<p class="failed">This report is incomplete: section {_e(k)} FAILED '
                     f'({_e(v)}).</p>' for k, v in failed.items())
    n_fail = sum(c["status"] == "FAIL" for c in vj["checks"])
    verdict = ("all checks pass" if vj["passed"] else f"{n_fail} check(s) FAIL")
    parts = [
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">",
        f"<title>circuitgen design report: α = {d.alpha:g} 1/s, f_c = {d.fc_hz:g} Hz</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Strain + force feedback controller: design report</h1>",
        f"<p>Build folder <code>{_e(Path(build_dir).resolve())}</code>, circuitgen "
        f"{_e(__version__)}, made {_e(time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime()))}. "
        f"Design after A. J. Fleming and K. K. Leang, <i>Integrated strain and force feedback "
        f"for high-performance control of piezoelectric actuators</i>, Sens. Actuators A 161 "
        f"(2010). Verification: <b class=\"{'PASS' if vj['passed'] else 'FAIL'}\">"
        f"{_e(verdict)}</b> ({len(vj['checks'])} checks, verify.json).</p>",
        banner,
        "<h2 id=\"sec-summary\">Paper against this design</h2>",
        _comparison_html(vj),
        "<p class=\"note\">This design's figures are those of <code>verify.json</code> "
        f"(printed to {_FMT_DIGITS} significant digits). The default plant is a single mode fitted "
        "to Figs. 12, 13, 15 and 16 at once (docs/plant-fit.md), and the departures over 10 % "
        "follow from it: resonance and bandwidth come out high (+9 %, +16 % for the default) "
        "because at α = 7700 1/s a single mode is damped enough for Fig. 15's triangle only "
        "when the whole mode moves up; the damping ratio stays below 0.557 and the closed-loop "
        "triangle above 6.7 nm (the corners ring at that damping ratio); the open-loop "
        "triangle lies below the paper's because the linear model has no hysteresis (only the "
        "resonance's ringing); the noise lies below Eq. 29 because the strain path is quieter "
        "and Eq. 29 takes π, not π/2, as the noise-bandwidth factor (docs/verification.md). "
        "The optimum α of this plant's root locus is "
        f"{opt[0]:.4g} 1/s (ζ_min = {opt[1]:.3f}).</p>",
        "<h2 id=\"sec-design\">Realized values</h2>", _design_html(syn, rec),
        "<h2 id=\"sec-stages\">Stages: ngspice against the ideal transfer functions</h2>",
        "<div class=\"grid\">",
        *[_img(k, pngs[k]) for k in ("stage-integrator", "stage-bridge", "stage-strain",
                                     "stage-force")],
        "</div>",
        "<h2 id=\"sec-loop\">Open and closed loop (Fig. 12)</h2>",
        "<p class=\"note\">Open loop: from the HV amplifier's input DRIVE; closed loop: from "
        "REF. Displacement in µm (1 V = 1 µm), force-sensor voltage before its capacitance.</p>",
        _img("loop-response", pngs["loop-response"]),
        "<h2 id=\"sec-rootlocus\">Root locus (Fig. 13)</h2>",
        _img("root-locus", pngs["root-locus"]),
        "<h2 id=\"sec-noise\">Noise (Fig. 5, Eqs. 28–29)</h2>",
        _img("noise", pngs["noise"]),
        "<p>Largest contributions to the closed-loop position noise (ngspice .noise, "
        f"{vj['figures']['closed_loop_noise']['band_hz'][0]:g} Hz–"
        f"{vj['figures']['closed_loop_noise']['band_hz'][1]:g} Hz, verify.json "
        "figures.closed_loop_noise.contributions_rms_m):</p>",
        _contrib_html(vj, syn),
        "<h2 id=\"sec-triangle\">130 Hz triangle, 600 nm p-p (Fig. 15)</h2>",
        _img("triangle", pngs["triangle"]),
        *[x for k, title in zip(_OPTIONAL, ("Hysteresis (Fig. 16)", "Creep (Fig. 17)"))
          if k in pngs for x in (f"<h2 id=\"sec-{k}\">{title}</h2>", _img(k, pngs[k]))],
        "<h2 id=\"sec-schematic\">Schematic (one channel)</h2>", schematic_html,
        "<h2 id=\"sec-bom\">Bill of materials</h2>", bom_html,
        "<h2 id=\"sec-verification\">Verification (verify.json)</h2>", _verify_html(vj),
        "</body></html>\n",
    ]
    return "\n".join(parts)


# --------------------------------------------------------------------------
MONTECARLO_PNG = "montecarlo-histograms"


def montecarlo_section(build_dir, digest):
    """(HTML, {png id: bytes}) of the Monte Carlo section when
    ``DIR/montecarlo.json`` exists (``circuitgen montecarlo``): a histogram
    of each figure against its [spec] limit and its worst-case corners, and
    the yield table; ("", {}) without it. A record of other netlists than
    the folder's (``digest``) is named, not drawn."""
    path = Path(build_dir) / MONTECARLO_FILE
    if not path.exists():
        return "", {}
    mc = json.loads(path.read_text(encoding="utf-8"))
    head = "<h2 id=\"sec-montecarlo\">Monte Carlo: yield over tolerances and temperature</h2>"
    if mc.get("digest") != digest:
        return (head + f"<p class=\"failed\">{_e(path.name)} was made from other netlists than "
                "the folder's: run circuitgen montecarlo again.</p>"), {}
    runs, units, req = mc["runs"], mc["units"], mc["requirements"]
    keys = [k for k in units if any(r["figures"].get(k) is not None for r in runs)]
    ncols = 4
    nrows = max(1, math.ceil(len(keys) / ncols))
    fig, axes = _figure(nrows, ncols, size=(12.0, 2.6 * nrows))
    for ax, k in zip(axes.flat, keys):
        x = np.array([r["figures"][k] for r in runs if r["figures"].get(k) is not None], float)
        ax.hist(x[np.isfinite(x)], bins=min(40, max(5, len(x) // 5)), color="#4a78b0")
        if k in req:
            ax.axvline(req[k]["limit"], color="#c0392b", lw=1.5,
                       label=f"{req[k]['kind']} limit")
        wc = mc.get("worst_case", {}).get(k)
        if wc and wc.get("worst_latched"):      # a latched board's figure: not drawn
            wc = None
        if wc and wc.get("worst") is not None:
            ax.axvline(wc["worst"], color="#555", ls="--", lw=1, label="worst-case corner")
        ax.set_title(f"{k} ({units[k]})" if units[k] else k, fontsize=9)
        ax.tick_params(labelsize=7)
        if k in req or (wc and wc.get("worst") is not None):
            ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    png = _png(fig)
    n = len(runs)
    rows = [[k, v["kind"], fmt(v["limit"]), v["unit"], str(mc["failures"].get(k, 0)),
             f"{1 - mc['failures'].get(k, 0) / n:.1%}" if n else ""] for k, v in req.items()]
    for k in ("stable", "op_headroom"):
        rows.append([k, "", "", "", str(mc["failures"].get(k, 0)),
                     f"{1 - mc['failures'].get(k, 0) / n:.1%}" if n else ""])
    b64 = base64.b64encode(png).decode("ascii")
    cap = ("Monte Carlo: each figure's runs, its [spec] limit and its worst-case corner "
           "(not drawn where that corner's board is latched)")
    text = "".join([
        head,
        f"<p>{n} runs, seed {mc['seed']}: <b>yield {mc['yield']:.1%}</b> "
        f"({_e(mc['requirements_source'])}). Distributions, figures and the worst case: "
        "docs/montecarlo.md; every run in montecarlo.json and montecarlo.csv.</p>",
        _table(["requirement", "kind", "limit", "unit", "runs failing", "runs passing"], rows),
        f'<figure><img id="fig-{MONTECARLO_PNG}" alt="{_e(cap)}" '
        f'src="data:image/png;base64,{b64}"><figcaption>{_e(cap)} '
        f"(<code>{REPORT_DIR}/{MONTECARLO_PNG}.png</code>)</figcaption></figure>"])
    return text, {MONTECARLO_PNG: png}


def report(build_dir, progress=None):
    """Write ``DIR/report.html`` and ``DIR/report/*.png`` for a build folder
    from its ``verify.json`` and ``results.npz``; no simulation runs.

    A BuildFolderError (exit 2) if the results are missing or were made from
    other netlists than the folder's (their digest differs). ``progress`` is
    called with "[k/n] ..." lines. Returns the path of report.html.

    A section that cannot be made (the schematic does not draw, bom.csv is
    missing) is shown in red with the reason; the report is still written,
    then :class:`~circuitgen.errors.ReportIncomplete` is raised naming the
    failed sections.
    """
    say = progress or (lambda msg: None)
    out = Path(build_dir)
    board = read_build(out)
    vpath, rpath = out / VERIFY_FILE, out / RESULTS_FILE
    for path in (vpath, rpath):
        if not path.exists():
            raise BuildFolderError(f"DIR = {out}: no {path.name} (run circuitgen verify {out} "
                                   "first; the report draws its results)")
    vj = json.loads(vpath.read_text(encoding="utf-8"))
    res = Results.load(rpath)
    for name, digest in ((VERIFY_FILE, vj.get("digest")), (RESULTS_FILE, res.digest)):
        if digest != board.digest:
            raise BuildFolderError(f"{out / name}: made from other netlists than the folder's "
                                   f"(digest {str(digest)[:12]}…, netlists {board.digest[:12]}…); "
                                   f"run circuitgen verify {out}")
    rec = board.record
    steps = ["stage Bode plots", "open and closed loop", "root locus", "noise",
             "130 Hz triangle", "writing report.html"]
    n = len(steps)
    k = 0

    def step():
        nonlocal k
        k += 1
        say(f"[{k}/{n}] report: {steps[k - 1]} ...")

    t0 = time.perf_counter()
    figs = {}
    step()
    figs.update(_stages(res, board))
    step()
    figs.update(_loop_response(res, board))
    step()
    opt = ideal.optimal_alpha(board.design)
    figs.update(_root_locus(board, opt))
    step()
    figs.update(_noise(res, board, vj))
    step()
    figs.update(_triangle(res, board, vj))
    figs.update(_nonlinear(res, vj))
    step()
    pngs = render_pngs({k_: figs[k_] for k_ in (*FIGURES, *OPTIONAL_FIGURES) if k_ in figs})
    failed = {}
    text = _html(out, board, vj, rec, pngs, opt, failed)
    mc_html, mc_pngs = montecarlo_section(out, board.digest)
    if mc_html:
        text = text.replace("</body></html>\n", mc_html + "\n</body></html>\n")
        pngs = {**pngs, **mc_pngs}
    files = {REPORT_FILE: text}
    files.update({f"{REPORT_DIR}/{k_}.png": v for k_, v in pngs.items()})
    write_build(out, files)
    say(f"      report written in {time.perf_counter() - t0:.1f} s: {out / REPORT_FILE}")
    if failed:
        raise ReportIncomplete(out / REPORT_FILE, failed)
    return out / REPORT_FILE
