"""The figures' vocabulary: every figure circuitgen verifies, requires or
draws in a Monte Carlo run, written once.

A :class:`Figure` is one figure: its id; its label for people (a
``str.format`` template where it needs run-time detail, a part reference, a
frequency, a band, which the check fills: :meth:`Figure.name`); its unit (SI,
as verify.json holds it); its kind, how its limit reads ('max': value ≤
limit, 'min': value ≥ limit, 'info': shown, never fails; 'abs', Monte Carlo
only: the magnitude counts); and where it has them the paper's value with its
source (§, Fig., Eq.), the [spec] key that limits it and its default limit.

Ids (:data:`FIGURES` is keyed by them):

* every check id verify produces: ``netlist.alpha_error_pct``,
  ``loop.bandwidth_hz``, ``paper.damping_db``, ``spec.damping_db``,
  ``noise.circuit_adds_pct``, ...; the paper's nonlinear figures
  ``paper.hysteresis_ol_pct`` ... only when the design asks for them;
* ``<prefix>.evaluation``, one for each group of verify: the row that says
  its figures could not be computed; the prefix is the group's first word
  (:func:`evaluation_id`: ``ac.evaluation`` for "AC stages");
* the pattern ``netlist.diff.*``, a part of channel.cir that differs from
  design.json (``netlist.diff.R3.value``), which :func:`figure` matches;
* ``spec.<key>`` for every [spec] key: its default (the ``Spec`` dataclass
  reads it, :func:`spec_default`) and the text of design.SOURCES
  (:func:`spec_source`). Seven are the checks of the spec group; three are
  no check (``check`` False): the noise band, a setting of the σ figures,
  and ``circuit_noise_adds_pct``, which ``noise.circuit_adds_pct`` checks;
* ``montecarlo.<key>``, a figure of one Monte Carlo run, ``<key>`` as
  montecarlo.json names it (:func:`montecarlo_figures`). They have ids of
  their own, not a check's, because each is computed its own way (from the
  run's values, its ngspice loop or the model as built), even where a check
  measures the same quantity; the label says how. Their kind is the
  direction of their worst case; one limited by a [spec] key names it and
  takes that key's kind and unit.

Groups: a check's group is its id's prefix through :data:`GROUP_OF_PREFIX`;
an evaluation row's is the group whose first word its prefix is.

The paper's figures (Fleming & Leang 2010) carry a :class:`Printed`: how the
report's comparison table prints them (a shorter quantity, the printed unit
and its factor from SI) and how verify finds the design's value.
"""

from __future__ import annotations

import string
from dataclasses import dataclass
from fnmatch import fnmatchcase
from typing import Any

__all__ = ["Figure", "Printed", "FIGURES", "GROUP_OF_PREFIX", "KINDS", "BEYOND_SWEEP",
           "figure", "check_figure", "group_of", "evaluation_id", "spec_default",
           "spec_source", "montecarlo_figures"]

#: how a limit reads: value ≤ limit, value ≥ limit, shown only; 'abs' (|value|
#: counts: the worse corner is the larger magnitude) for Monte Carlo figures
KINDS = ("max", "min", "info", "abs")

#: check id prefix -> group (verify's groups, in verify's order; "nonlinear"
#: holds only its evaluation row, its figures being paper.*)
GROUP_OF_PREFIX = {
    "netlist": "netlist", "dc": "DC", "path_trim": "DC", "stages": "AC stages", "loop": "closed loop",
    "transient": "transient", "limits": "limits", "noise": "noise",
    "protection": "protection", "spec": "spec", "paper": "paper", "nonlinear": "nonlinear",
    "montecarlo": "Monte Carlo",
}


@dataclass(frozen=True)
class Printed:
    """How a comparison table prints a figure: ``quantity`` (shorter than
    the label), ``unit`` and ``scale`` (SI → that unit), and ``method``:
    how verify finds the design's value."""

    quantity: str
    unit: str
    scale: float
    method: str


@dataclass(frozen=True)
class Figure:
    """One figure of the vocabulary (module text).

    ``label`` may hold ``str.format`` fields that the check fills
    (:meth:`name`). ``paper`` is the paper's value (SI) and ``source`` where
    it is reported, or where a default comes from. ``spec_key`` is the
    [spec] key that limits the figure; ``default`` its default limit (the
    [spec] default on a ``spec.<key>`` entry; loop.op_headroom_v's fixed one,
    which the Monte Carlo holds its runs to as well). ``note``: the rest of a
    ``spec.<key>``'s design.SOURCES text. ``compared_unit``: for a comparison
    (an error in % or dB), the unit of the two values it compares. ``check``:
    whether verify produces it as a check."""

    id: str
    label: str
    unit: str
    kind: str = "max"
    paper: float | None = None
    source: str = ""
    spec_key: str | None = None
    default: float | None = None
    note: str = ""
    compared_unit: str = ""
    printed: Printed | None = None
    check: bool = True

    @property
    def group(self) -> str:
        """The group of its id (:func:`group_of`)."""
        return group_of(self.id)

    @property
    def fields(self) -> tuple[str, ...]:
        """The format fields of the label, in order."""
        return tuple(f for _, f, _, _ in string.Formatter().parse(self.label) if f)

    def name(self, **fields: Any) -> str:
        """The label with its fields filled; a KeyError for a field left
        out, a TypeError for one the label does not have."""
        want = set(self.fields)
        extra = set(fields) - want
        if extra:
            raise TypeError(f"{self.id}: the label has no field {', '.join(sorted(extra))}")
        missing = want - set(fields)
        if missing:
            raise KeyError(f"{self.id}: the label needs {', '.join(sorted(missing))}")
        return self.label.format(**fields)

    @property
    def default_limit(self) -> float:
        """The default limit; a ValueError for a figure that has none."""
        if self.default is None:
            raise ValueError(f"{self.id} has no default limit")
        return self.default


def group_of(check_id: str) -> str:
    """The group of a check id: its prefix's, or for ``<prefix>.evaluation``
    the group whose first word the prefix is."""
    prefix, _, rest = check_id.partition(".")
    if rest == "evaluation":
        for g in GROUP_OF_PREFIX.values():
            if evaluation_id(g) == check_id:
                return g
    try:
        return GROUP_OF_PREFIX[prefix]
    except KeyError:
        raise KeyError(f"{check_id}: its prefix {prefix!r} is no group") from None


def evaluation_id(group: str) -> str:
    """The id of a group's row for figures that could not be computed."""
    return f"{group.split()[0].lower()}.evaluation"


# the table ------------------------------------------------------------------

_TABLE: list[Figure] = []


def _add(fid: str, label: str, unit: str, kind: str = "max", **kw: Any) -> Figure:
    f = Figure(fid, label, unit, kind, **kw)
    _TABLE.append(f)
    return f


def _paper(key: str, quantity: str, unit: str, value: float, source: str,
           printed: Printed) -> Figure:
    """paper.<key>: the paper's figure beside this design's (INFO)."""
    return _add(f"paper.{key}", f"{quantity} ({source})", unit, "info", paper=value,
                source=source, printed=printed)


def _spec(key: str, label: str, unit: str, kind: str, note: str, like: Figure | None = None,
          paper: float | None = None, default: float | None = None, source: str = "",
          check: bool = True) -> Figure:
    """spec.<key>: a [spec] key, its default and its design.SOURCES text.
    ``like``: the paper.* figure whose value and source it takes; ``paper``:
    the paper's value of a figure with no paper.* row. The default is the
    paper's value unless given."""
    if like is not None:
        paper, source = like.paper, like.source
    return _add(f"spec.{key}", label, unit, kind, paper=paper, source=source, spec_key=key,
                default=paper if default is None else default, note=note, check=check)


def _mc(key: str, label: str, unit: str = "", kind: str = "info", spec: bool = False) -> Figure:
    """montecarlo.<key>; ``spec``: limited by the [spec] key <key>."""
    if spec:
        s = next(f for f in _TABLE if f.id == f"spec.{key}")
        unit, kind = s.unit, s.kind
    return _add(f"montecarlo.{key}", label, unit, kind, spec_key=key if spec else None,
                check=False)


# quantities more than one label names
_ALPHA = "integrator gain α = k_pos/(R·C)"
_RESONANCE = "open-loop resonance"
_DAMPING = "damping of the resonance"
_BANDWIDTH = "closed-loop −3 dB bandwidth"
_ZETA = "smallest closed-loop damping ratio"
_SIGMA = "closed-loop position noise σ"
_SIX_SIGMA = "closed-loop position noise 6σ"
_TRIANGLE = "130 Hz triangle, {} loop: deviation {}"
_STRAIN_PATH = "strain path POS/(SGP−SGN)"
_FORCE_PATH = "force path POS/FSENSE"
_OPERATING_POINT = "operating point {t_ms:g} ms after start-up, REF = 0: "
_HEADROOM = "smallest amplifier headroom to its swing limit"
_CLAMP_MARGIN = ("DRIVE clamp levels, worst case, inside the HV amplifier's input range: "
                 "smallest margin")
_LOOP_BENCH = "ngspice .ac, loop bench"
_NOISE_BAND = "ngspice .noise at the displacement over the [spec] noise band"
_TRAN = "ngspice .tran, loop bench"
_NONLINEAR = "ngspice .tran, nonlinear plant"
#: the stages.bridge_amp_bandwidth_hz label's ``bound`` when the −3 dB point
#: lies beyond the sweep (its end is then a lower bound)
BEYOND_SWEEP = " (at least: beyond the sweep)"

# netlist: the values read back against the request
for _key, _q, _u in (("alpha", _ALPHA, "1/s"), ("fc", "crossover f_c = 1/(2π R C)", "Hz"),
                     ("g_h", "force-path gain g_H", "V/V"),
                     ("g_l", "strain-path gain g_L (referred to the designed bridge gain)", "V/V"),
                     ("bridge_gain", "bridge-amplifier gain 1 + K/RG", "V/V"),
                     ("f_hp", "force-sensor high-pass 1/(2π R_bias C_sensor)", "Hz")):
    _add(f"netlist.{_key}_error_pct", f"{_q}: realized vs requested", "%", compared_unit=_u)
_add("netlist.diff_balance_pct", "difference amplifier: REF gain over POS gain − 1", "%")
_add("netlist.ref_common_mode_m", "position moved by {cm_mv:g} mV common to REF and REFN, "
     "worst case of the difference amplifier's four resistors at their tolerance", "m")
_add("netlist.reference_cap_min_f", "{part} output capacitance ({refs}), at least", "F", "min")
_add("netlist.reference_cap_max_f", "{part} output capacitance ({refs}), at most", "F")
_add("netlist.orderable_missing", "components with no orderable part", "")
_add("netlist.resistor_power_ratio", "worst-case resistor dissipation / rating ({ref})", "×")
_add("netlist.capacitor_voltage_margin", "smallest capacitor rating / rails' span ({ref})", "×",
     "min")
_add("netlist.signal_capacitor_max_f", "largest filter/integrator capacitor ({ref})", "F")
for _cid in ("filter_resistor", "integrator_resistor"):
    _add(f"netlist.{_cid}_noise_share_pct", "{ref} noise power share of its path at POS", "%")
_add("netlist.diff.*", "{ref} differs from the design ({what})", "", "info")

# DC
_add("dc.untrimmed_offset_m", "worst-case untrimmed offset at the displacement", "m", "info")
_add("dc.trim_covers_offset", "bridge trim range over the worst-case untrimmed offset", "",
     "min")
_add("dc.trim_fine_covers_step", "narrow bridge trim's range over the coarse pair's residual",
     "", "min")
_add("dc.trim_resolution_m", "bridge trim resolution at the displacement", "m")
_add("dc.trim_setting_stability_m", "bridge trimmer's setting stability at the displacement", "m")
_add("dc.cable_offset_m", "gauge cable's offset at the displacement (three-wire residual)", "m",
     "info")
_add("dc.thermal_emf_m", "thermal EMF at the gauges' tabs, at the displacement (stated "
     "gradient)", "m", "info")
_add("dc.apparent_strain_m_per_k", "gauges' apparent strain (thermal output) per K of the "
     "stage, at the displacement", "m/K", "info")
_add("dc.drift_m_per_k", "zero drift of the board at the displacement", "m/K")
_add("dc.gain_mismatch_pct", "worst-case mismatch of the paths' sensitivities", "%")
_add("dc.ina_linear_untrimmed", "in-amp output before the trim, worst case", "V")
_add("dc.trim_setting", "bridge trim setting verify ran with (R_lower/R_p; limit: the board's)",
     "", "info")
_add("dc.models_offset_m", "untrimmed offset of the models in use at the displacement (SG at "
     "rest)", "m")
_add("dc.trimmed_position_m", "closed-loop DC position at REF = 0 on the board verify ran", "m")
_add("path_trim.range_pct", "path-gain trim ({ref}): reach from mid, the nearer end, vs the "
     "sensors' and board's combined worst case", "%", "min")
_add("path_trim.resolution_pct", "path-gain trim ({ref}): one adjustability step, steeper end",
     "%")

# AC stages
_add("stages.alpha", "integrator α, |DRIVE/(REF−POS)|·ω over 1 Hz–1 kHz", "1/s", "info",
     paper=7700.0, source="Fig. 13, §6",
     printed=Printed("integrator gain α", "1/s", 1.0,
                     "ngspice .ac, |DRIVE/(REF−POS)|·ω over 1 Hz–1 kHz"))
_add("stages.alpha_vs_request_pct", "integrator α: ngspice vs the request", "%")
_add("stages.alpha_error_pct", "integrator α: ngspice vs its R and C", "%")
_add("stages.integrator_mag_db", "integrator |H| vs α/s, {f_lo:g} Hz–{f_hi:.3g} Hz", "dB")
_add("stages.integrator_phase_deg", "integrator phase vs α/s, {f_lo:g} Hz–{f_hi:.3g} Hz", "°")
_add("stages.excitation_error_pct", "bridge excitation V(SGEXC) at the operating point", "%")
_add("stages.bridge_sensitivity_error_pct", "bridge (SGP−SGN)/d at f_lo vs S_s/A_v", "%")
_add("stages.rfi_filter_db", "bridge (SGP−SGN)/d at {f_khz:.3g} kHz against f_lo: RFI filter",
     "dB")
_add("stages.bridge_gain_error_pct", "bridge amplifier gain 0.01 Hz–1 kHz vs 1 + K/RG", "%")
_add("stages.bridge_amp_bandwidth_hz", "bridge amplifier −3 dB bandwidth{bound}", "Hz", "info")
for _pid, _path in (("strain", _STRAIN_PATH), ("force", _FORCE_PATH)):
    _add(f"stages.{_pid}_path_error_pct",
         f"{_path}: complex error / pass band, 0.01 Hz–100 kHz", "%")
    _add(f"stages.{_pid}_path_mag_db", f"{_path}: |H| error in band", "dB")
    _add(f"stages.{_pid}_path_phase_deg", f"{_path}: phase error in band", "°")
_add("stages.path_mismatch_pct",
     "strain vs force path: POS per metre of displacement, difference", "%")
_add("stages.fc_error_pct", "crossover f_c measured vs requested", "%")
_add("stages.flatness_db", "|F_H + F_L| flatness 0.01 Hz–10 kHz", "dB")
_add("stages.flatness_corners_db",
     "|F_H + F_L| flatness with the filter's R and C at their tolerance corners", "dB")
_add("stages.sensor_lead_deg", "force-sensor phase lead at f_c", "°")

# closed loop
_add("loop.pos_monitor_load_pct", "POS monitor into {load:g} Ω: POS over the loop's position "
     "estimate vs R_L/(R_L + R_iso) of the design, 1 Hz", "%")
_add("loop.ref_to_d_mag_db", "REF→d: ngspice vs python-control |H|, 1 Hz–20 kHz", "dB")
_add("loop.ref_to_d_phase_deg", "REF→d: ngspice vs python-control phase, 1 Hz–20 kHz", "°")
_add("loop.resonance_error_pct", f"{_RESONANCE}: ngspice vs python-control", "%",
     compared_unit="Hz")
_add("loop.damping_error_db", f"{_DAMPING}: ngspice vs python-control", "dB",
     compared_unit="dB")
_add("loop.bandwidth_error_pct", f"{_BANDWIDTH}: ngspice vs python-control", "%",
     compared_unit="Hz")
_add("loop.bandwidth_hz", f"{_BANDWIDTH} (ngspice)", "Hz", "info")
_add("loop.damping_ratio_error", "smallest damping ratio: ngspice fit vs python-control", "")
_POLES = _add("loop.max_pole_real", "largest real part of the closed-loop poles (python-control)",
              "1/s")
_add("loop.op_headroom_v", _OPERATING_POINT + _HEADROOM, "V", "min", default=1.0)
_add("loop.op_displacement_m", _OPERATING_POINT + "displacement", "m")
_add("loop.step_error_pct", "step {step_nm:g} nm: ngspice vs python-control over the last 5 ms",
     "%")
_add("loop.step_headroom_v", f"step: {_HEADROOM}", "V", "min")

# transient
for _tag in ("open", "closed"):
    _add(f"transient.triangle_{_tag}_error_pct",
         _TRIANGLE.format(_tag, "p-p") + ", ngspice vs python-control", "%")
_add("transient.full_range_headroom_v",
     "{pp_um:.3g} µm p-p at 130 Hz about mid-range: smallest output headroom to the swing limit",
     "V", "min")

# limits
_add("limits.drive_range_v",
     "DRIVE inside the HV amplifier's input range [{lo:g}, {hi:g}] V in every closed-loop "
     "transient: smallest margin", "V", "min")
_add("limits.drive_isolation_ohm", "DRIVE isolation resistor {ref} into {cable_nf:g} nF of cable",
     "Ω", "min")
_add("limits.full_step_drive_peak_v",
     "full-range step: how far DRIVE overshoots the HV amplifier's input range", "V")
_add("limits.clamp_hold_error_v",
     "recovery run, DRIVE on each clamp: largest deviation from the clamp's static level for "
     "the ERR of the moment", "V")
_add("limits.recovery_s",
     "recovery from saturation: REF beyond the range's top, back to {mid:.3g} V at "
     "{back_ms:.4g} ms, beyond its bottom, back at {back2_ms:.4g} ms: settling to {band:.0%} "
     "of the stroke, the longer of the two", "s")
_add("limits.clamp_margin_v", _CLAMP_MARGIN, "V", "min")
_add("limits.clamp_window_v",
     "DRIVE clamp thresholds (inner corners) outside the full-range triangle: smallest room",
     "V", "min")
_add("limits.clamp_phase_margin_deg",
     "DRIVE clamp loop: phase margin (analytic, crossover G/(R_s C_i))", "°", "min")
_add("limits.clamp_leak_position_m",
     "DRIVE clamp diodes' reverse leakage into int_n, as a position error (maximum I_R)", "m")
_add("limits.full_step_final_error_pct",
     "full-range step {bottom:.3g} V → {top:.3g} V: ngspice vs python-control over the last 1 ms",
     "%")
_add("limits.triangle_pp_m",
     "130 Hz full-range triangle about mid-range ({mid:.3g} V at DRIVE): p-p tested", "m", "info")

# noise
_add("noise.circuit_adds_pct",
     "strain path: the circuit's noise over the bridge's own at {at_hz:g} Hz, added", "%",
     spec_key="circuit_noise_adds_pct")
_add("noise.strain_white_error_pct",
     "strain path white density at 1 kHz: ngspice vs the part figures", "%")
_add("noise.strain_corner_hz", "strain path 1/f corner", "Hz", "info")
_add("noise.force_vs_paper_opa606",
     "force path at 1 Hz / Eq. 10 with the paper's 2 fA/√Hz (OPA606)", "×", "info")
_add("noise.force_eq10_error_pct",
     "force path vs Eq. 10 (i_n of buffer and bias resistor into C, plus e_n and the input "
     "protection's series resistors), 1 Hz–1 kHz", "%")
_add("noise.sigma_error_pct",
     "closed-loop σ: ngspice .noise vs part figures × python-control loop", "%")
_add("noise.sigma_over_formula",
     "closed-loop σ / paper formula N_d·√(3.14 f_c) with this N_d", "×", "info")
_add("noise.sigma_over_first_order",
     "closed-loop σ / N_d·√((π/2)·f_c) (white strain noise through F_L)", "×", "info")
_add("noise.pos_sigma_vs_design_pct",
     "closed-loop σ at POS over the noise band: as found vs as designed (ngspice)", "%")
_add("noise.pos_over_d", "closed-loop σ at POS / σ at the displacement", "×", "info")
_add("noise.gauge_noise_vs_ac_pct",
     "gauge-1 transfer to displacement: .noise vs .ac, 0.1 Hz–10 kHz", "%")
_add("noise.gauge_ac_vs_python_control_pct",
     "gauge-1 transfer to displacement: .ac vs python-control", "%")

# protection
_add("protection.bridge_series_ohm", "bridge input series resistance into the in-amps' node, "
     "smallest side, as found", "Ω", "min")
_add("protection.fault_current_a",
     "±{step_v:g} V step behind the sensor's C: peak current into FSENSE", "A")
_add("protection.fault_input_v", "±{step_v:g} V sensor step: the buffer's +IN beyond the rails",
     "V")
_add("protection.leakage_offset_v",
     "worst-case DC at the buffer input: (clamp I_R,max + buffer I_B,max)·R_b", "V")
_add("protection.board_esd_offset_v",
     "leakage_offset_v with the board's ESD pair on the FSENSE connector pin (synth.board)", "V")
_add("protection.f_hp_shift_pct", "f_hp with the clamp's leakage resistance vs 1/(2π R_b C_s)",
     "%")
_add("protection.entry_tvs_clamp_v",
     "power entry's TVS: clamp at I_pp vs the lowest absolute maximum on its net (synth.board)",
     "V")
_add("protection.analog_rail_under_clamp_v",
     "analog rail behind the LDO with its input at the TVS's clamp, worst", "V")
for _tag, _case in (("g1", "gauge 1 open"), ("g2", "gauge 2 open"),
                    ("gu", "bridge cable unplugged")):
    _add(f"protection.fault_{_tag}_v", f"{_case}: FAULT (ngspice), at least", "V", "min")
_add("protection.fault_nominal_v", "FAULT with the bridge whole (ngspice), at most", "V")
_add("protection.fault_trip_margin_v", "open-gauge comparator's trip level at the in-amp's "
     "output (values read back, at their tolerance): its least distance inside [operation's "
     "most, the swing]", "V", "min")
_add("protection.fault_force_open_v", "force sensor unplugged at the far end of the longest "
     "cable: FAULT (ngspice), its least over the run's last 20 µs", "V", "min")
_add("protection.fault_force_connected_v", "force sensor connected at its smallest capacitance: "
     "FAULT (ngspice), its most over the run's second half", "V")
_add("protection.force_detect_margin", "presence detector's loop gain: its least factor from "
     "|L| = 1 (connected below, unplugged above), parts as built", "", "min")
_add("protection.noise_added_pct", "input protection's noise added to the total at POS, 100 Hz",
     "%")

# the paper's figures (Fleming & Leang 2010), SI, each with the report's print
_P_RES = _paper("resonance_hz", _RESONANCE, "Hz", 2400.0, "§2",
                Printed(_RESONANCE, "Hz", 1.0, _LOOP_BENCH))
_P_DAMP = _paper("damping_db", _DAMPING, "dB", 33.0, "§6, Fig. 12",
                 Printed(_DAMPING, "dB", 1.0,
                         _LOOP_BENCH + "; open-loop peak over closed-loop peak"))
_P_BW = _paper("bandwidth_hz", _BANDWIDTH, "Hz", 1800.0, "§6, Fig. 12",
               Printed(_BANDWIDTH, "Hz", 1.0, _LOOP_BENCH))
_P_ZETA = _paper("damping_ratio", _ZETA, "", 0.557, "Fig. 13",
                 Printed(_ZETA, "", 1.0,
                         "least-damped pole pair fitted to the ngspice closed loop"))
_paper("sigma_m", _SIGMA, "m", 0.11e-9, "Eq. 29", Printed(_SIGMA, "nm RMS", 1e9, _NOISE_BAND))
_P_6S = _paper("noise_pp_m", _SIX_SIGMA, "m", 0.67e-9, "Eq. 29",
               Printed(_SIX_SIGMA, "nm p-p", 1e9, _NOISE_BAND))
_tri = {}
for _tag, _loop, _what, _v in (("ol", "open", "p-p", 45e-9), ("ol", "open", "RMS", 10e-9),
                               ("cl", "closed", "p-p", 6.7e-9), ("cl", "closed", "RMS", 1.9e-9)):
    _tri[_tag, _what] = _paper(f"tri_{_tag}_{_what.replace('-', '').lower()}_m",
                               _TRIANGLE.format(_loop, _what), "m", _v, "Fig. 15",
                               Printed(f"triangle deviation, {_loop} loop", f"nm {_what}", 1e9,
                                       _TRAN))
# the nonlinear tests (verify.nonlinear), %, when the design has their tables
for _key, _q, _v, _src in (
        ("hysteresis_ol_pct", "10 Hz sine to 150 V p-p, open loop: hysteresis", 8.5, "Fig. 16"),
        ("hysteresis_cl_pct", "10 Hz sine to 150 V p-p, closed loop: hysteresis", 0.46,
         "Fig. 16"),
        ("creep_ol_pct", "196 V step held 50 s, open loop: creep", 9.7, "Fig. 17"),
        ("creep_cl_pct", "196 V step held 50 s, closed loop: drift", 0.0, "Fig. 17")):
    _paper(_key, _q, "%", _v, _src, Printed(_q, "%", 1.0, _NONLINEAR))

# [spec]: every key, in the order of the Spec dataclass
_spec("noise_band_min_hz", "noise band of the σ figures, from", "Hz", "info",
      "band of the noise σ figures, from 0.1 Hz (a setting, never a requirement)",
      default=0.1, check=False)
_spec("noise_band_max_hz", "noise band of the σ figures, to", "Hz", "info",
      "band of the noise σ figures, to 100 kHz (a setting, never a requirement)",
      default=100e3, check=False)
_spec("strain_noise_m_per_rthz", "strain-path white noise density", "m/√Hz", "max",
      "measured strain-sensor noise ≈ 20 pm/√Hz", paper=20e-12, source="§3.2, Fig. 5")
_spec("noise_6sigma_m", f"{_SIX_SIGMA} over the noise band ({{band_min_hz:g}} Hz–"
      "{band_max_hz:g} Hz)", "m", "max",
      "closed-loop position noise 6σ ≈ 0.67 nm p-p", like=_P_6S)
_spec("bandwidth_hz", _BANDWIDTH, "Hz", "min", "closed-loop −3 dB bandwidth 1.8 kHz", like=_P_BW)
_spec("damping_db", _DAMPING, "dB", "min", "the resonance damped by 33 dB", like=_P_DAMP)
_spec("damping_ratio", _ZETA, "", "min", "closed-loop damping ratio 0.557", like=_P_ZETA)
_spec("step_settling_s", "2 % settling time of a small step", "s", "max",
      "2 % settling time of a small step. No figure in the paper: derived, 4/(ζ ω_n) with "
      "ζ = 0.557 at 1.8 kHz is 0.6 ms; 1 ms allowed", default=1e-3)
_spec("tracking_pp_m", "130 Hz, 600 nm p-p triangle: closed-loop deviation p-p", "m", "max",
      "closed-loop tracking error 6.7 nm p-p on the 130 Hz, 600 nm p-p triangle",
      like=_tri["cl", "p-p"])
_spec("circuit_noise_adds_pct", "the circuit's noise over the strain bridge's own at 100 Hz, "
      "added", "%", "max",
      "the circuit adds at most 10 % (in quadrature) to the strain bridge's own noise at "
      "100 Hz. Not a paper figure: required by default for the paper's 350 Ω bridge (the one "
      "it was asked of), INFO for another gauge unless set here (verify's "
      "noise.circuit_adds_pct)", default=10.0, source="issue 9", check=False)

# each group's row for figures that could not be computed (verify.check_results)
for _g in dict.fromkeys(v for k, v in GROUP_OF_PREFIX.items() if k != "montecarlo"):
    _add(evaluation_id(_g), f"{_g}: figures could not be computed", "")

# a Monte Carlo run's figures, as montecarlo.json names them (run_figures)
_mc("alpha", "integrator gain α = k_pos/(R C)", "1/s")
_mc("fc_hz", "complementary-filter crossover 1/(2π R C)", "Hz")
_mc("g_h", "force-path gain g_H", "V/V")
_mc("g_l", "strain-path gain g_L (referred to the designed bridge gain)", "V/V")
_mc("path_mismatch", "strain-path over force-path POS per metre, − 1 (from the values)",
    kind="abs")
_mc("path_mismatch_untrimmed", "path mismatch with the drawn sensor sensitivities, the path "
    "trim at mid (from the values)")
_mc("bandwidth_hz", f"{_BANDWIDTH} (ngspice)", spec=True)
_mc("damping_db", f"{_DAMPING} (ngspice)", spec=True)
_mc("damping_ratio", "smallest damping ratio, fitted to ngspice", spec=True)
_mc("max_pole_real", _POLES.label, _POLES.unit, _POLES.kind)
_mc("noise_6sigma_m", "6σ position noise over the noise band (part figures × loop)", spec=True)
_mc("strain_noise_m_per_rthz", "strain-path white noise density (part figures)", spec=True)
_mc("tracking_pp_m", "130 Hz, 600 nm p-p triangle: deviation p-p (python-control)", spec=True)
_mc("step_settling_s", "2 % settling of a small step (python-control)", spec=True)
_mc("dc_displacement_m", "untrimmed DC offset: the stage's displacement at the operating point, "
    "REF = 0 (ngspice .op; the netlist's own imbalance, no op-amp offsets)", "m")
_mc("op_headroom_v", "operating point: smallest amplifier headroom to its swing limit "
    "(ngspice .op)", "V")


def _validated(table: list[Figure]) -> dict[str, Figure]:
    """{id: figure}; a ValueError for an id twice, a kind that is not one, a
    prefix that is no group, a [spec] entry without its default."""
    out: dict[str, Figure] = {}
    for f in table:
        if f.id in out:
            raise ValueError(f"figure {f.id} twice")
        if f.kind not in KINDS or (f.kind == "abs" and f.check):
            raise ValueError(f"{f.id}: kind {f.kind!r}")
        group_of(f.id)
        if (f.id.startswith("spec.") and f.id != evaluation_id("spec")
                and (f.default is None or f.spec_key != f.id[5:])):
            raise ValueError(f"{f.id}: a [spec] entry needs its key and default")
        out[f.id] = f
    return out


#: every figure, by id (module text)
FIGURES: dict[str, Figure] = _validated(_TABLE)
_PATTERNS = tuple(f for f in _TABLE if "*" in f.id)


def figure(fid: str) -> Figure:
    """The figure of an id (a pattern entry's for an id it matches); a
    KeyError naming the id for one not in the vocabulary."""
    f = FIGURES.get(fid)
    if f is None:
        f = next((p for p in _PATTERNS if fnmatchcase(fid, p.id)), None)
    if f is None:
        raise KeyError(f"{fid}: not in the figures' vocabulary (circuitgen.model.figures)")
    return f


def check_figure(check_id: str) -> Figure:
    """:func:`figure` of a check id; a KeyError for a figure that is no check."""
    f = figure(check_id)
    if not f.check:
        raise KeyError(f"{check_id}: a figure of the vocabulary, but no check")
    return f


def spec_default(key: str) -> float:
    """The default of the [spec] key ``key``."""
    d = FIGURES[f"spec.{key}"].default
    assert d is not None
    return d


def spec_source(key: str) -> str:
    """Where the [spec] key's default comes from (design.SOURCES): 'minimum'
    or 'maximum', the source, the note; a setting's note alone."""
    f = FIGURES[f"spec.{key}"]
    if f.kind == "info":
        return f.note
    bound = "minimum" if f.kind == "min" else "maximum"
    return f"{bound}; {f.source}: {f.note}" if f.source else f"{bound}; {f.note}"


def montecarlo_figures() -> dict[str, Figure]:
    """{key as montecarlo.json names it: figure} of a Monte Carlo run, in order."""
    return {fid.removeprefix("montecarlo."): f for fid, f in FIGURES.items()
            if fid.startswith("montecarlo.")}

