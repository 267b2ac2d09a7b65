"""The report's Monte Carlo section, drawn from ``DIR/montecarlo.json``
(``circuitgen montecarlo``): histograms against the [spec] limits and the
yield table."""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path

import numpy as np

from circuitgen.io.folder import MONTECARLO_FILE, REPORT_DIR
from circuitgen.report.html import esc, fmt, table
from circuitgen.report.plots import figure, png_bytes

__all__ = ["MONTECARLO_PNG", "montecarlo_section"]

MONTECARLO_PNG = "montecarlo-histograms"


def montecarlo_section(build_dir: str | Path, digest: str) -> tuple[str, dict[str, bytes]]:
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
        return (head + f"<p class=\"failed\">{esc(path.name)} was made from other netlists than "
                "the folder's: run circuitgen montecarlo again.</p>"), {}
    runs, units, crit = mc["runs"], mc["units"], mc["criteria"]
    # the criteria that hold a run figure to a limit in its own unit
    req = {v["figure"]: v for v in crit.values() if v.get("figure")}
    keys = [k for k in units if any(r["figures"].get(k) is not None for r in runs)]
    ncols = 4
    nrows = max(1, math.ceil(len(keys) / ncols))
    fig, axes = figure(nrows, ncols, size=(12.0, 2.6 * nrows))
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
    png = png_bytes(fig)
    n = len(runs)
    rows = [[k, v["kind"], fmt(v["limit"]), v["unit"], str(mc["failures"].get(k, 0)),
             f"{1 - mc['failures'].get(k, 0) / n:.1%}" if n else ""] for k, v in crit.items()]
    b64 = base64.b64encode(png).decode("ascii")
    cap = ("Monte Carlo: each figure's runs, its [spec] limit and its worst-case corner "
           "(not drawn where that corner's board is latched)")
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

