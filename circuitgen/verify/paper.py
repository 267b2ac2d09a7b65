"""The user's [spec] rows and the paper's figures beside this design's.

A spec value is a PASS/FAIL requirement only when the design file set it
(``Design.spec_required``); otherwise it is the paper's figure, shown as an
INFO row. The paper rows ``paper.<key>`` are always INFO, in SI units. Their
names, units, the paper's values and the [spec] defaults are the figures'
vocabulary's (:mod:`circuitgen.model.figures`)."""

from __future__ import annotations

from typing import Any

from circuitgen.io.readback import BuiltBoard
from circuitgen.model.figures import FIGURES
from circuitgen.verify.checks import VerifyResult
from circuitgen.verify.nonlinear import NONLINEAR_PAPER

__all__ = ["PAPER", "SPEC_ROWS", "paper_checks", "spec_checks", "design_figures"]

#: The paper's reported figures (SI) and where each is reported, by key
#: (paper.<key>; the nonlinear tests' are verify.nonlinear's)
PAPER: dict[str, tuple[float, str]] = {
    fid.removeprefix("paper."): (f.paper, f.source) for fid, f in FIGURES.items()
    if fid.startswith("paper.") and f.paper is not None
    and fid.removeprefix("paper.") not in NONLINEAR_PAPER}

#: the [spec] keys of the spec group's rows (spec.<key>), in the order of Spec
SPEC_ROWS: tuple[str, ...] = tuple(f.spec_key for fid, f in FIGURES.items()
                                   if fid.startswith("spec.") and f.check and f.spec_key)


def design_figures(res: VerifyResult) -> dict[str, float]:
    """This design's figures under the paper's and the spec's keys (SI)."""
    f = res.figures
    cl = f["closed_loop"]["ngspice"]
    tri = f["triangle_130hz_600nm"]
    nz = f["closed_loop_noise"]
    return {"resonance_hz": cl["resonance_hz"], "damping_db": cl["damping_db"],
            "bandwidth_hz": cl["bandwidth_hz"], "damping_ratio": f["damping_ratio"]["ngspice_fit"],
            "sigma_m": nz["sigma_m"], "noise_pp_m": nz["six_sigma_pp_m"],
            "tri_ol_pp_m": tri["open"]["pp_m"], "tri_ol_rms_m": tri["open"]["rms_m"],
            "tri_cl_pp_m": tri["closed"]["pp_m"], "tri_cl_rms_m": tri["closed"]["rms_m"],
            # the [spec] keys that name a figure otherwise
            "strain_noise_m_per_rthz": f["strain_noise"]["white_m_per_rthz"],
            "noise_6sigma_m": nz["six_sigma_pp_m"], "tracking_pp_m": tri["closed"]["pp_m"],
            "step_settling_s": f["step"]["settling_s"]}


def paper_checks(board: BuiltBoard, res: VerifyResult) -> None:
    """The paper.<key> rows (INFO) of :data:`PAPER`."""
    fig = design_figures(res)
    z = res.figures["damping_ratio"]["ngspice_fit"]
    why = {"tri_ol_pp_m": "linear model, no hysteresis: the open loop shows only the "
                          "resonance's ringing",
           "tri_cl_pp_m": f"the corners' ringing at ζ = {z:.2f} (the paper's model: 0.557)",
           "noise_pp_m": "σ from ngspice .noise at the displacement over the noise band; the "
                         "paper's 0.67 nm is Eq. 29 at f_c = 10 Hz"}
    for key, (pv, _src) in PAPER.items():
        res.add(f"paper.{key}", fig[key], pv, reference=pv,
                why=why.get(key, "the stage model: see docs/plant-fit.md for what is left"))


def spec_checks(board: BuiltBoard, res: VerifyResult) -> None:
    """The spec.<key> rows: PASS/FAIL for a key the design file set, INFO
    with the paper's figure otherwise."""
    d = board.design
    fig = design_figures(res)
    band: dict[str, Any] = {"band_min_hz": d.spec.noise_band_min_hz,
                            "band_max_hz": d.spec.noise_band_max_hz}
    for key in SPEC_ROWS:
        required = key in d.spec_required
        limit = getattr(d.spec, key)
        cid = f"spec.{key}"
        res.add(cid, fig[key], limit, kind=None if required else "info", reference=limit,
                why="required by the design file's [spec]" if required else
                "the paper's figure (the default [spec]); set it in [spec] to require it",
                **(band if FIGURES[cid].fields else {}))
