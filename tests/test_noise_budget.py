"""The analytic noise budget (design.json) against ngspice .noise on the
real netlist: each group of sources, integrated and at spot frequencies."""

import math

import numpy as np
import pytest

from circuitgen.bench import channel_bench
from circuitgen.budget import budget, pos_noise_densities
from circuitgen.models import KT4


def _device_ref(dev):
    """'r.x1.xu4.xa1.rnoise_en' -> 'U4'; 'r.x1.r2' -> 'R2'; 'rgauge1' -> 'RGAUGE1'."""
    parts = dev.split(".")
    if len(parts) >= 3 and parts[1] == "x1":
        p = parts[2]
        return "U" + p[2:] if p.startswith("xu") else p.upper()
    return parts[-1].upper()


def _groups_of_refs(syn):
    ckt = syn.circuit
    g = {"RGAUGE1": "bridge", "RGAUGE2": "bridge"}
    for c in ckt.components:
        r = c.role
        if r.startswith("bridge.dummy"):
            g[c.ref] = "bridge"
        elif r.startswith(("ina.", "gain_l.")):
            g[c.ref] = "strain circuit"
        elif r.startswith(("force.", "gain_h.")):
            g[c.ref] = "force circuit"
        elif r in ("filter.r", "pos.amp"):
            g[c.ref] = "filter and POS"
    return g


@pytest.fixture(scope="module")
def noise_run(ngspice, ref_build):
    out, syn = ref_build
    deck = channel_bench(out, syn.design, ref_ac=1.0,
                         analyses=[".noise v(pos) VREF dec 20 0.1 10k 1"])
    plots = dict(ngspice.run(deck))
    spectra = next(v for n, v in plots.items() if "onoise_spectrum" in v)
    totals = next(v for n, v in plots.items() if "onoise_total" in v)
    return syn, spectra, totals


def test_hand_value_of_bridge_noise():
    """350 Ω at 300 K is 2.41 nV/√Hz (FACTS.md): the constant the budget uses."""
    assert abs(math.sqrt(KT4 * 350) / 2.41e-9 - 1) < 0.005


@pytest.mark.ngspice
def test_integrated_groups_match_ngspice(noise_run):
    syn, spectra, totals = noise_run
    groups = _groups_of_refs(syn)
    sim = {}
    for k, v in totals.items():
        if not k.startswith("onoise_total_") or k.endswith(("_thermal", "_1overf")):
            continue
        ref = _device_ref(k[len("onoise_total_"):])
        g = groups.get(ref)
        if g:
            sim[g] = sim.get(g, 0.0) + float(np.real(v[0])) ** 2
    ana = budget(syn, fmin=0.1, fmax=10e3)["groups_rms_v"]
    for g in ("bridge", "strain circuit", "force circuit"):
        assert abs(math.sqrt(sim[g]) / ana[g] - 1) < 0.03, (g, math.sqrt(sim[g]), ana[g])
    total = float(np.real(totals["onoise_total"][0]))
    ana_total = budget(syn, fmin=0.1, fmax=10e3)["pos_rms_v"]["total"]
    assert abs(total / ana_total - 1) < 0.03


@pytest.mark.ngspice
@pytest.mark.parametrize("f0", [1.0, 10.0, 100.0, 1000.0])
def test_spot_density_matches_ngspice(noise_run, f0):
    syn, spectra, _ = noise_run
    f = np.real(spectra["frequency"])
    sim = float(np.exp(np.interp(np.log(f0), np.log(f), np.log(np.real(spectra["onoise_spectrum"])))))
    ana = math.sqrt(sum(v[0] ** 2 for v in pos_noise_densities(syn, [f0]).values()))
    assert abs(sim / ana - 1) < 0.03, (f0, sim, ana)


def test_circuit_noise_stated_and_white_part_small(ref_build):
    """In the white region the circuit adds little to the bridge's noise:
    the in-amp's 1 nV/√Hz beside the bridge's 2.41 nV/√Hz adds ≈ 8 % (hand:
    √(1 + (1.0² + (1.5 pA·175 Ω·√2)²)/2.41²) − 1)."""
    _, syn = ref_build
    b = budget(syn)
    hand = math.sqrt(1 + (1.0 ** 2 + (1.5e-3 * 175 * math.sqrt(2)) ** 2) / 2.41 ** 2) - 1
    # at 100 Hz F_L has cut the strain path, the force path's own noise shows
    assert 100 * hand < b["at_100hz"]["circuit_adds_pct"] < 25
    assert 0 < b["circuit_adds_pct"] < 60
