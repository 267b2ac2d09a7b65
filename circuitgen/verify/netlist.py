"""Checks on the circuit read back from channel.cir: what its values
realize against the request, and what differs from what build wrote."""

import itertools

from ..readback import design_circuit
from ..synth import realized_figures
from .checks import realization_limit_pct

__all__ = ["netlist_checks", "worst_case"]

_NAMES = {"alpha": ("integrator gain α = k_pos/(R·C)", "1/s"),
          "fc": ("crossover f_c = 1/(2π R C)", "Hz"),
          "g_h": ("force-path gain g_H", "V/V"),
          "g_l": ("strain-path gain g_L (referred to the designed bridge gain)", "V/V"),
          "bridge_gain": ("bridge-amplifier gain 1 + K/RG", "V/V"),
          "f_hp": ("force-sensor high-pass 1/(2π R_bias C_sensor)", "Hz")}


def worst_case(fn, circuit, refs):
    """Largest |fn(circuit')| over the corners of ``refs`` at the ends of
    their tolerances (2^n corners)."""
    comps = [circuit[r] for r in refs]
    worst = 0.0
    for signs in itertools.product((-1, 1), repeat=len(comps)):
        var = circuit.with_values({c.ref: c.value * (1 + s * c.tolerance)
                                   for c, s in zip(comps, signs)})
        worst = max(worst, abs(fn(var)))
    return worst


def path_mismatch(design, circuit, alpha):
    """Strain-path over force-path sensitivity to displacement, − 1."""
    r = realized_figures(design, circuit, alpha)
    return (r["g_l"]["realized"] / r["g_l"]["requested"]) / \
        (r["g_h"]["realized"] / r["g_h"]["requested"]) - 1


def path_refs(circuit):
    return [c.ref for c in circuit.components if c.kind == "R" and
            (c.role == "ina.rg" or c.role.startswith(("gain_l.", "gain_h.")))]


def netlist_checks(board, res):
    d, r = board.design, board.realized
    lim = realization_limit_pct(d)
    for key, (name, unit) in _NAMES.items():
        v = r[key]
        res.add(f"netlist.{key}_error_pct", "netlist", f"{name}: realized vs requested",
                abs(v["error_pct"]), lim, "%", reference=v["requested"],
                why=f"from the values in channel.cir: {v['realized']:.6g} {unit} for "
                    f"{v['requested']:.6g} {unit}; E-series realization ≤ {lim:g} %")
    gen = design_circuit(board.record["components"])
    alpha = board.alpha_requested
    bal_lim = 100 * worst_case(lambda c: realized_figures(d, c, alpha)["diff_balance"]["realized"],
                               gen, [gen.by_role(f"err.r{i}").ref for i in (1, 2, 3, 4)])
    res.add("netlist.diff_balance_pct", "netlist",
            "difference amplifier: REF gain over POS gain − 1", abs(r["diff_balance"]["error_pct"]),
            bal_lim + 1e-9, "%",
            why=f"the four matched resistors at their ±{gen.by_role('err.r1').tolerance * 100:g} % "
                f"corners give up to {bal_lim:.3g} %; beyond it the loop holds POS at a scaled REF")
    # the reference's output capacitor: its range is a datasheet rule for
    # stability, which the macro-model (an ideal regulator) cannot show
    from ..parts import PARTS
    ref_u = board.circuit.by_role("exc.ref")
    part = PARTS[ref_u.part]
    caps = [c for c in board.circuit.components if c.kind == "C" and c.value is not None
            and set(n.lower() for n in c.nodes) == {ref_u.nodes[1].lower(), "0"}]
    c_out = sum(c.value for c in caps)
    names = ", ".join(c.ref for c in caps) or "none"
    why = (f"{part.name} is stable with {part.cout_min_f * 1e6:g}–{part.cout_max_f * 1e6:g} µF "
           f"at its output ({part.datasheet}); a datasheet rule, which its macro-model (an "
           "ideal regulator) cannot show")
    res.add("netlist.reference_cap_min_f", "netlist",
            f"{part.name} output capacitance ({names}), at least", c_out, part.cout_min_f, "F",
            "min", why=why)
    res.add("netlist.reference_cap_max_f", "netlist",
            f"{part.name} output capacitance ({names}), at most", c_out, part.cout_max_f, "F",
            why=why)
    refs = path_refs(gen)
    mm_lim = 100 * worst_case(lambda c: path_mismatch(d, c, alpha), gen, refs)
    res.figures["path_mismatch_limit_pct"] = mm_lim
    res.figures["realized"] = {k: v["realized"] for k, v in r.items()}
    for diff in board.differences:
        res.add(f"netlist.diff.{diff.ref}.{diff.what}", "netlist",
                f"{diff.ref} differs from the design ({diff.what})", float("nan"), float("nan"),
                "", "info", why=diff.text)
