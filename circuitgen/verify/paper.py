"""The user's [spec] rows and the paper's figures beside this design's.

A spec value is a PASS/FAIL requirement only when the design file set it
(``Design.spec_required``); otherwise it is the paper's figure, shown as an
INFO row. The paper rows ``paper.<key>`` are always INFO, in SI units."""

__all__ = ["PAPER", "SPEC_ROWS", "paper_checks", "spec_checks"]

#: The paper's reported figures (SI) and where each is reported.
PAPER = {
    "resonance_hz": (2400.0, "§2"),
    "damping_db": (33.0, "§6, Fig. 12"),
    "bandwidth_hz": (1800.0, "§6, Fig. 12"),
    "damping_ratio": (0.557, "Fig. 13"),
    "sigma_m": (0.11e-9, "Eq. 29"),
    "noise_pp_m": (0.67e-9, "Eq. 29"),
    "tri_ol_pp_m": (45e-9, "Fig. 15"), "tri_ol_rms_m": (10e-9, "Fig. 15"),
    "tri_cl_pp_m": (6.7e-9, "Fig. 15"), "tri_cl_rms_m": (1.9e-9, "Fig. 15"),
}

_PAPER_NAMES = {
    "resonance_hz": ("open-loop resonance", "Hz"),
    "damping_db": ("damping of the resonance", "dB"),
    "bandwidth_hz": ("closed-loop −3 dB bandwidth", "Hz"),
    "damping_ratio": ("smallest closed-loop damping ratio", ""),
    "sigma_m": ("closed-loop position noise σ", "m"),
    "noise_pp_m": ("closed-loop position noise 6σ", "m"),
    "tri_ol_pp_m": ("130 Hz triangle, open loop: deviation p-p", "m"),
    "tri_ol_rms_m": ("130 Hz triangle, open loop: deviation RMS", "m"),
    "tri_cl_pp_m": ("130 Hz triangle, closed loop: deviation p-p", "m"),
    "tri_cl_rms_m": ("130 Hz triangle, closed loop: deviation RMS", "m"),
}

#: [spec] key: (name, unit, 'max' or 'min', design figure key)
SPEC_ROWS = {
    "strain_noise_m_per_rthz": ("strain-path white noise density", "m/√Hz", "max",
                                "strain_white_m_per_rthz"),
    "noise_6sigma_m": ("closed-loop position noise 6σ over the noise band", "m", "max",
                       "noise_pp_m"),
    "bandwidth_hz": ("closed-loop −3 dB bandwidth", "Hz", "min", "bandwidth_hz"),
    "damping_db": ("damping of the resonance", "dB", "min", "damping_db"),
    "damping_ratio": ("smallest closed-loop damping ratio", "", "min", "damping_ratio"),
    "step_settling_s": ("2 % settling time of a small step", "s", "max", "step_settling_s"),
    "tracking_pp_m": ("130 Hz, 600 nm p-p triangle: closed-loop deviation p-p", "m", "max",
                      "tri_cl_pp_m"),
}


def design_figures(res):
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
            "strain_white_m_per_rthz": f["strain_noise"]["white_m_per_rthz"],
            "step_settling_s": f["step"]["settling_s"]}


def paper_checks(board, res):
    fig = design_figures(res)
    z = res.figures["damping_ratio"]["ngspice_fit"]
    why = {"tri_ol_pp_m": "linear model, no hysteresis: the open loop shows only the "
                          "resonance's ringing",
           "tri_cl_pp_m": f"the corners' ringing at ζ = {z:.2f} (the paper's model: 0.557)",
           "noise_pp_m": "σ from ngspice .noise at the displacement over the noise band; the "
                         "paper's 0.67 nm is Eq. 29 at f_c = 10 Hz"}
    for key, (pv, src) in PAPER.items():
        name, unit = _PAPER_NAMES[key]
        res.add(f"paper.{key}", "paper", f"{name} ({src})", fig[key], pv, unit, "info", pv,
                why.get(key, "the stage model: see docs/plant-fit.md for what is left"))


def spec_checks(board, res):
    d = board.design
    fig = design_figures(res)
    band = f"{d.spec.noise_band_min_hz:g} Hz–{d.spec.noise_band_max_hz:g} Hz"
    for key, (name, unit, kind, fkey) in SPEC_ROWS.items():
        required = key in d.spec_required
        limit = getattr(d.spec, key)
        res.add(f"spec.{key}", "spec", name + (f" ({band})" if "noise_6sigma" in key else ""),
                fig[fkey], limit, unit, kind if required else "info", limit,
                "required by the design file's [spec]" if required else
                "the paper's figure (the default [spec]); set it in [spec] to require it")
