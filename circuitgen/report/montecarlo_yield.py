"""The report's Monte Carlo section, drawn from ``DIR/montecarlo.json``
(``circuitgen montecarlo``): histograms against the [spec] limits and the
yield table."""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from circuitgen.io.folder import MONTECARLO_FILE, REPORT_DIR
from circuitgen.report.html import esc, fmt, table
from circuitgen.report.plots import figure, png_bytes

if TYPE_CHECKING:  # for the annotations only: matplotlib is heavy, imported where it draws
    from matplotlib.figure import Figure

__all__ = ["MONTECARLO_PNG", "MONTECARLO_READING", "histogram_figure", "montecarlo_section"]

MONTECARLO_PNG = "montecarlo-histograms"

#: the Monte Carlo figure's caption: what to look at in it
MONTECARLO_READING = (
    "Where the bulk of the runs lies against its [spec] limit (red): runs beyond the line fail "
    "it, and the gap between the bulk and the line is the margin; the dashed grey line is the "
    "worst-case corner, every toleranced part at the end that worsens the figure (not drawn "
    "where that corner's board is latched). Each histogram spans the bulk of its runs; the "
    "note under it counts the runs outside that span and names a line that lies off it.")

#: SI prefixes a histogram may print its figure in (scale, prefix)
_PREFIXES = ((1e-15, "f"), (1e-12, "p"), (1e-9, "n"), (1e-6, "µ"), (1e-3, "m"), (1.0, ""),
             (1e3, "k"), (1e6, "M"))
#: units a prefix may go in front of (the others are printed as they are)
_PREFIXED = {"m", "s", "V", "A", "F", "Hz", "m/√Hz", "Ω"}
#: the bulk of a figure's runs: within this many interquartile ranges of the
#: quartiles (Tukey's far-out fence); the other runs are counted, not drawn
_FENCE_IQR = 3.0


def _prefix(unit: str, size: float) -> tuple[float, str]:
    """(scale, printed unit): the SI prefix that prints ``size`` between 1
    and 1000 when ``unit`` takes one, else (1, unit)."""
    if unit not in _PREFIXED or not size > 0:
        return 1.0, unit
    scale, pre = next(((k, p) for k, p in reversed(_PREFIXES) if size >= k), _PREFIXES[0])
    return scale, pre + unit


def _bulk(x: np.ndarray) -> tuple[float, float]:
    """The span of the bulk of ``x``: the runs within _FENCE_IQR
    interquartile ranges of the quartiles (all runs when they do not spread)."""
    q1, q3 = np.percentile(x, [25, 75])
    iqr = q3 - q1
    if not iqr > 0:
        return float(x.min()), float(x.max())
    inside = x[(x >= q1 - _FENCE_IQR * iqr) & (x <= q3 + _FENCE_IQR * iqr)]
    return float(inside.min()), float(inside.max())


def _bins(x: np.ndarray) -> np.ndarray | int:
    """Histogram bins of ``x``: one per value when the runs take a few
    values on a grid (a settling time found to the transient's step), else
    up to 40 over its span."""
    u = np.unique(x)
    if 1 < len(u) <= 40:
        step = float(np.min(np.diff(u)))
        k = (u - u[0]) / step
        if np.allclose(k, np.round(k), atol=1e-3):
            return np.arange(u[0] - step / 2, u[-1] + step, step)
    return min(40, max(5, len(x) // 5))


def histogram_figure(mc: dict[str, Any]) -> Figure:
    """The histograms of a Monte Carlo record (montecarlo.json as a dict):
    per figure, the count of runs (y, "runs") over the figure in one printed
    unit (x, plain tick labels: an SI prefix chosen for the spread, a
    figure that hardly moves drawn as its deviation from the median), binned
    over the bulk of the runs (:func:`_bulk`) so that one outlying run
    cannot squash the others into one bar, its [spec] limit and worst-case
    corner drawn where they fall near the bulk; a note under each counts the
    runs outside the drawn span, those with no figure, and names a line off
    it."""
    # matplotlib is a heavy optional dependency: imported here, when a report is drawn
    from matplotlib.ticker import MaxNLocator
    runs, units = mc["runs"], mc["units"]
    # the criteria (verify's check ids) that hold a run figure to a limit in its own unit
    req = {v["figure"]: v for v in mc["criteria"].values() if v.get("figure")}

    def value(r: dict[str, Any], k: str) -> float:
        v = r["figures"].get(k)
        return float("nan") if v is None else float(v)

    keys = [k for k in units if any(math.isfinite(value(r, k)) for r in runs)]
    ncols = 4
    nrows = max(1, math.ceil(len(keys) / ncols))
    fig, axes = figure(nrows, ncols, size=(12.0, 3.0 * nrows))
    fig.subplots_adjust(hspace=0.7, wspace=0.32, top=1 - 0.2 / (3.0 * nrows),
                        bottom=0.75 / (3.0 * nrows))
    for ax, k in zip(axes.flat, keys):
        allx = np.array([value(r, k) for r in runs])
        x = allx[np.isfinite(allx)]
        lo, hi = _bulk(x)
        med = float(np.median(x))
        unit = units[k]
        ref, ref_text = 0.0, ""
        if hi - lo < 1e-4 * abs(med):     # hardly moves: its deviation from the median
            digits = min(12, max(4, math.ceil(math.log10(abs(med) / max(hi - lo, 1e-300))) + 1))
            ref = float(f"{med:.{digits}g}")
            rs, ru = _prefix(unit, abs(ref))
            ref_text = f" − {ref / rs:.{digits}g} {ru}".rstrip()
        scale, shown = _prefix(unit, max(abs(lo - ref), abs(hi - ref), hi - lo))

        def printed(v: float, whole: bool = False) -> str:
            """A figure as the histogram prints it (a deviation from ``ref``
            with its sign), or ``whole``, in its own prefix."""
            if whole or not ref:
                sc, u = _prefix(unit, abs(v)) if whole else (scale, shown)
                return f"{v / sc:.4g}" + (f" {u}" if u else "")
            return f"{(v - ref) / scale:+.4g}" + (f" {shown}" if shown else "")
        lines = []
        if k in req:
            lines.append((float(req[k]["limit"]), f"{req[k]['kind']} limit", "#c0392b", "-"))
        wc = mc.get("worst_case", {}).get(k)
        if wc and not wc.get("worst_latched") and wc.get("worst") is not None:
            lines.append((float(wc["worst"]), "worst-case corner", "#555", "--"))
        span = hi - lo if hi > lo else max(abs(med) * 1e-3, 1e-30)
        near = [ln for ln in lines if lo - span <= ln[0] <= hi + span]
        a, b = min([lo] + [ln[0] for ln in near]), max([hi] + [ln[0] for ln in near])
        pad = 0.04 * (b - a if b > a else span)
        a, b = a - pad, b + pad
        drawn = (x[(x >= lo) & (x <= hi)] - ref) / scale
        ax.hist(drawn, bins=_bins(drawn), color="#4a78b0")
        for pos, label, color, style in near:
            ax.axvline((pos - ref) / scale, color=color, ls=style, lw=1.5 if style == "-" else 1,
                       label=label)
        ax.set_xlim((a - ref) / scale, (b - ref) / scale)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=4))
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4, integer=True))
        ax.set_xlabel(f"{k}{ref_text} ({shown})" if shown else f"{k}{ref_text}", fontsize=8)
        ax.set_ylabel("runs", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, axis="y", alpha=0.3)
        if near:
            ax.legend(fontsize=6)
        notes = []
        outside = int(np.sum((x < lo) | (x > hi)))
        if outside:
            far = np.sort(x[(x < lo) | (x > hi)])
            notes.append(f"{outside} of {len(x)} run{'s' * (len(x) != 1)} outside the drawn span: "
                         + ", ".join(printed(v) for v in far[:2]) + (" …" if outside > 2 else ""))
        if len(x) < len(allx):
            missing = len(allx) - len(x)
            notes.append(f"{missing} run{'s' * (missing != 1)} with no figure (not extracted)")
        for pos, label, _c, _s in lines:
            if not any(pos == ln[0] for ln in near):
                notes.append(f"{label} {printed(pos, whole=True)}: off the chart, "
                             f"{'left' if pos < lo else 'right'}")
        if notes:
            ax.text(0.0, -0.36, "\n".join(notes), transform=ax.transAxes, fontsize=6.5,
                    va="top", ha="left", color="#a04000")
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    return fig


def montecarlo_section(build_dir: str | Path, digest: str) -> tuple[str, dict[str, bytes]]:
    """(HTML, {png id: bytes}) of the Monte Carlo section when
    ``DIR/montecarlo.json`` exists (``circuitgen montecarlo``): the
    histograms of :func:`histogram_figure` and the yield table; ("", {})
    without it. A record of other netlists than the folder's (``digest``)
    is named, not drawn."""
    path = Path(build_dir) / MONTECARLO_FILE
    if not path.exists():
        return "", {}
    mc = json.loads(path.read_text(encoding="utf-8"))
    head = "<h2 id=\"sec-montecarlo\">Monte Carlo: yield over tolerances and temperature</h2>"
    if mc.get("digest") != digest:
        return (head + f"<p class=\"failed\">{esc(path.name)} was made from other netlists than "
                "the folder's: run circuitgen montecarlo again.</p>"), {}
    runs, crit = mc["runs"], mc["criteria"]
    fig = histogram_figure(mc)
    png = png_bytes(fig)
    n = len(runs)
    rows = [[k, v["kind"], fmt(v["limit"]), v["unit"], str(mc["failures"].get(k, 0)),
             f"{1 - mc['failures'].get(k, 0) / n:.1%}" if n else ""] for k, v in crit.items()]
    b64 = base64.b64encode(png).decode("ascii")
    cap = MONTECARLO_READING
    text = "".join([
        head,
        f"<p>{n} runs, seed {mc['seed']}: <b>yield {mc['yield']:.1%}</b> "
        f"({esc(mc['criteria_source'])}). Distributions, figures and the worst case: "
        "docs/montecarlo.md; every run in montecarlo.json and montecarlo.csv.</p>",
        table(["verify check", "kind", "limit", "unit", "runs failing", "runs passing"], rows),
        f'<figure><img id="fig-{MONTECARLO_PNG}" alt="{esc(cap)}" '
        f'src="data:image/png;base64,{b64}"><figcaption>{esc(cap)} '
        f"(<code>{REPORT_DIR}/{MONTECARLO_PNG}.png</code>)</figcaption></figure>"])
    return text, {MONTECARLO_PNG: png}

