"""The part library: the active parts circuitgen may place, each described by
its datasheet figures (typical values at 25 °C, ±15 V) and where each comes
from. circuitgen.emit.models turns these figures into ngspice macro-models; no vendor
model file is used.

Figures marked "derived" are not printed as such in the datasheet and are
computed from one that is; the derivation is given beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitgen.core.errors import ParameterError

__all__ = ["OpAmp", "InAmp", "Reference", "DiodePair", "Part", "InputRating", "INPUT_RATINGS",
           "PARTS", "part", "amplifier", "ROLES", "SupplyRating", "SUPPLY_RATINGS"]


@dataclass(frozen=True)
class OpAmp:
    """A voltage-feedback operational amplifier, single pole."""

    name: str
    maker: str
    kind: str
    aol_db: float          # open-loop gain, dB
    gbw_hz: float          # gain-bandwidth product, Hz
    slew_v_per_s: float    # slew rate, V/s
    swing_v: float         # output headroom to each rail at a 10 kΩ load, V
    en_v: float            # input voltage noise density at en_at_hz, V/√Hz
    fnc_hz: float          # 1/f corner of the voltage noise, Hz
    in_a: float            # input current noise density, A/√Hz
    rout_ohm: float        # open-loop output resistance, Ω
    iout_a: float          # output current capability, A
    datasheet: str
    sources: dict[str, str] = field(default_factory=dict)
    pins: tuple[str, ...] = ("+IN", "-IN", "OUT", "V+", "V-")
    en_at_hz: float = 1e3  # frequency at which the datasheet gives en_v, Hz
    in_fnc_hz: float = 0.0  # 1/f corner of the current noise (0: white), Hz; in_a is at 1 kHz

    @property
    def en_white_v(self) -> float:
        """White voltage noise: the datasheet's density at en_at_hz with the
        1/f part taken out, e_n/√(1 + f_nc/f)."""
        return self.en_v / (1 + self.fnc_hz / self.en_at_hz) ** 0.5

    @property
    def in_white_a(self) -> float:
        """White current noise: the 1 kHz figure with its 1/f part taken out."""
        return self.in_a / (1 + self.in_fnc_hz / 1e3) ** 0.5

    def in_at(self, f: ArrayLike) -> NDArray[np.float64]:
        """Current noise density (A/√Hz) at the frequencies ``f``, 1/f part included."""
        return self.in_white_a * np.sqrt(1 + self.in_fnc_hz / np.asarray(f, dtype=float))


@dataclass(frozen=True)
class InAmp:
    """An instrumentation amplifier, G = 1 + gain_k_ohm / RG."""

    name: str
    maker: str
    kind: str
    gain_k_ohm: float      # gain equation constant, Ω
    en_in_v: float         # input-stage noise at 1 kHz, V/√Hz (referred to input)
    en_out_v: float        # output-stage noise, V/√Hz (referred to output)
    fnc_hz: float          # 1/f corner of the input noise, Hz
    in_a: float            # input current noise density at 1 kHz, A/√Hz
    in_fnc_hz: float       # 1/f corner of the current noise, Hz
    bw_hz_g100: float      # −3 dB bandwidth at G = 100, Hz
    bw_hz_g1: float        # −3 dB bandwidth at G = 1, Hz
    slew_v_per_s: float
    swing_v: float
    datasheet: str
    sources: dict[str, str] = field(default_factory=dict)
    pins: tuple[str, ...] = ("+IN", "-IN", "RG1", "RG2", "REF", "OUT", "V+", "V-")

    @property
    def en_in_white_v(self) -> float:
        """White input noise: the 1 kHz figure with the 1/f part taken out."""
        return self.en_in_v / (1 + self.fnc_hz / 1e3) ** 0.5

    @property
    def in_white_a(self) -> float:
        """White current noise: the 1 kHz figure with its 1/f part taken out."""
        return self.in_a / (1 + self.in_fnc_hz / 1e3) ** 0.5

    def in_at(self, f: ArrayLike) -> NDArray[np.float64]:
        """Current noise density (A/√Hz) at the frequencies ``f``, 1/f part included.

        >>> print(f"{float(PARTS['AD8429'].in_at(1e3)[()]) * 1e12:.3g} pA/rtHz")
        1.5 pA/rtHz
        """
        return self.in_white_a * np.sqrt(1 + self.in_fnc_hz / np.asarray(f, dtype=float))


@dataclass(frozen=True)
class Reference:
    """A series voltage reference."""

    name: str
    maker: str
    kind: str
    vout_v: float
    dropout_v: float
    en_v: float            # output noise density, V/√Hz (white, derived)
    iout_a: float
    datasheet: str
    sources: dict[str, str] = field(default_factory=dict)
    pins: tuple[str, ...] = ("VIN", "OUT", "GND", "TRIM/NR")
    cout_min_f: float = 0.0        # output capacitance for stability, F
    cout_max_f: float = float("inf")
    c_nr_f: float = 1e-6           # noise-reduction capacitor at TRIM/NR, F
    r_nr_ohm: float = 1e3          # internal resistance the NR capacitor filters with, Ω
    nr_noise_ratio: float = 1.0    # output noise without C_NR over with it, in nr_band_hz
    nr_band_hz: tuple[float, float] = (0.1, 10e3)

    def _nr_integral(self) -> float:
        """∫|1/(1 + jf/f_nr)|² df over nr_band_hz, f_nr = 1/(2π R_NR C_NR)."""
        f_nr = 1 / (2 * math.pi * self.r_nr_ohm * self.c_nr_f)
        f1, f2 = self.nr_band_hz
        return f_nr * (math.atan(f2 / f_nr) - math.atan(f1 / f_nr))

    @property
    def en_amp_v(self) -> float:
        """White noise of the output amplifier (not filtered by C_NR), derived
        so that with C_NR the band's noise is en_v's over nr_noise_ratio: the
        rest, en_bg_v, is the bandgap's, low-passed by R_NR·C_NR."""
        f1, f2 = self.nr_band_hz
        b, i = f2 - f1, self._nr_integral()
        x2 = self.en_v ** 2 * (b / self.nr_noise_ratio ** 2 - i) / (b - i)
        return math.sqrt(max(x2, 0.0))

    @property
    def en_bg_v(self) -> float:
        """White bandgap noise referred to the output (filtered by C_NR)."""
        return math.sqrt(self.en_v ** 2 - self.en_amp_v ** 2)


@dataclass(frozen=True)
class DiodePair:
    """Two low-leakage diodes in series in one package (D1: A → CA, D2: CA → K),
    the usual clamp of a node to two rails (CA on the node, A and K on the
    rails) or between two clamp drivers.

    The ngspice model is the junction (``is_a``, ``n``, ``rs_ohm``, ``cj0_f``;
    a B current source, models.diode_pair_model says why; ``bv_v`` is not
    modelled) in parallel with a leakage resistance that gives the
    datasheet's reverse current at ``ir_at_v`` (typical value; ``ir_max_a``
    is the guaranteed one, for worst-case budgets)."""

    name: str
    maker: str
    kind: str
    is_a: float            # junction saturation current, A (derived)
    n: float               # emission coefficient (derived)
    rs_ohm: float          # series resistance, Ω (derived)
    cj0_f: float           # zero-bias junction capacitance, F
    bv_v: float            # breakdown voltage, V
    vr_max_v: float        # continuous reverse voltage, V
    if_max_a: float        # continuous forward current, one diode, A
    ifsm_1ms_a: float      # non-repetitive peak forward current for 1 ms, A
    ir_typ_a: float        # reverse current, typical, A at ir_at_v
    ir_max_a: float        # reverse current, maximum, A at ir_at_v
    ir_at_v: float         # reverse voltage of the leakage figures, V
    datasheet: str
    sources: dict[str, str] = field(default_factory=dict)
    pins: tuple[str, ...] = ("A", "K", "CA")

    @property
    def r_leak_ohm(self) -> float:
        """Leakage resistance of one diode from the typical reverse current."""
        return self.ir_at_v / self.ir_typ_a


#: Any part of the library.
Part = Union["OpAmp", "InAmp", "Reference", "DiodePair"]

PARTS: dict[str, Part] = {
    "OPA140": OpAmp(
        name="OPA140", maker="Texas Instruments",
        kind="JFET-input precision op-amp (electrometer-grade bias and current noise)",
        aol_db=126.0, gbw_hz=11e6, slew_v_per_s=20e6, swing_v=0.2,
        en_v=5.1e-9, fnc_hz=10.0, in_a=0.8e-15, rout_ohm=10.0, iout_a=0.036,
        datasheet="TI SBOS498, OPAx140, Electrical Characteristics (±15 V)",
        sources={
            "aol_db": "open-loop voltage gain, typ. 126 dB",
            "gbw_hz": "gain-bandwidth product, 11 MHz",
            "slew_v_per_s": "slew rate, 20 V/µs",
            "swing_v": "rail-to-rail output, within ≈0.2 V of the rails at 10 kΩ",
            "en_v": "input voltage noise density, 5.1 nV/√Hz at 1 kHz",
            "fnc_hz": "derived: 0.1–10 Hz noise 250 nV p-p (÷6.6 → 38 nV RMS) "
                      "with 5.1 nV/√Hz at 1 kHz gives a 1/f corner ≈ 10 Hz",
            "in_a": "input current noise density, 0.8 fA/√Hz at 1 kHz",
            "in_fnc_hz": "0, white: JFET input, the gate leakage's shot noise (no 1/f part given)",
            "iout_a": "short-circuit current, ±36 mA",
        }),
    "OPA192": OpAmp(
        name="OPA192", maker="Texas Instruments",
        kind="precision e-trim CMOS op-amp, rail-to-rail in and out, 36 V",
        aol_db=132.0, gbw_hz=10e6, slew_v_per_s=20e6, swing_v=0.1,
        en_v=5.5e-9, fnc_hz=380.0, in_a=1.5e-15, rout_ohm=10.0, iout_a=0.065,
        datasheet="TI SBOS620, OPAx192, Electrical Characteristics (±15 V)",
        sources={
            "aol_db": "open-loop voltage gain, typ. 132 dB",
            "gbw_hz": "gain-bandwidth product, 10 MHz",
            "slew_v_per_s": "slew rate, 20 V/µs",
            "swing_v": "rail-to-rail output, within ≈0.1 V of the rails at 10 kΩ",
            "en_v": "input voltage noise density, 5.5 nV/√Hz at 1 kHz",
            "fnc_hz": "derived: 0.1–10 Hz noise 1.3 µV p-p (÷6.6 → 0.2 µV RMS) "
                      "with 5.5 nV/√Hz at 1 kHz gives a 1/f corner ≈ 380 Hz "
                      "(check the 0.1–10 Hz figure against the current datasheet)",
            "in_a": "input current noise density, 1.5 fA/√Hz",
            "in_fnc_hz": "0, white: CMOS input, shot noise (no 1/f part given)",
            "iout_a": "short-circuit current, ±65 mA",
        }),
    "AD8429": InAmp(
        name="AD8429", maker="Analog Devices",
        kind="ultralow-noise instrumentation amplifier, G = 1 + 6 kΩ/RG",
        gain_k_ohm=6000.0, en_in_v=1.0e-9, en_out_v=45e-9, fnc_hz=10.0,
        in_a=1.5e-12, in_fnc_hz=100.0, bw_hz_g100=1.2e6, bw_hz_g1=15e6, slew_v_per_s=22e6,
        swing_v=1.2,
        datasheet="ADI AD8429 data sheet, Rev. B: Features, Specifications (Table 2, ±15 V) and Typical Performance "
                  "Characteristics",
        sources={
            "gain_k_ohm": "gain equation G = 1 + 6 kΩ/RG",
            "en_in_v": "Specifications, noise: input voltage noise e_ni 1 nV/√Hz at 1 kHz",
            "en_out_v": "Specifications, noise: output voltage noise e_no 45 nV/√Hz",
            "fnc_hz": "read from the Typical Performance Characteristics figure 'Voltage Noise "
                      "Spectral Density vs. Frequency' (RTI, G = 1000: the 1 nV/√Hz floor meets "
                      "the 1/f slope near 10 Hz); the 0.1–10 Hz RTI figure at G = 1000 "
                      "(≈ 50 nV p-p, ÷ 6.6 → 7.6 nV RMS) gives the same: σ² = e_n²·(f_nc·ln 100 + "
                      "9.9 Hz) → f_nc ≈ 10 Hz. The figure's number and page, and the 50 nV p-p, were "
                      "not confirmed against the PDF in this session",
            "in_a": "Specifications, noise: current noise spectral density 1.5 pA/√Hz at 1 kHz",
            "in_fnc_hz": "read from the Typical Performance Characteristics figure 'Current Noise "
                         "Spectral Density vs. Frequency': the 1.5 pA/√Hz floor meets the 1/f rise "
                         "near 100 Hz (≈ 15 pA/√Hz at 1 Hz). Cross-checked with ADI's own SPICE "
                         "model (issue 21: the strain path's density at SG with it, 3.54 µV/√Hz "
                         "at 1 Hz and 10.3 at 0.1 Hz, implies 96–100 Hz). The figure's number and "
                         "page were not confirmed against the PDF in this session; the "
                         "specifications' 0.1–10 Hz current-noise p-p figure was not used",
            "bw_hz_g100": "−3 dB bandwidth 1.2 MHz at G = 100",
            "bw_hz_g1": "−3 dB bandwidth 15 MHz at G = 1",
            "slew_v_per_s": "slew rate, 22 V/µs",
            "swing_v": "output swing, ≈1.2 V from each rail at 10 kΩ",
        }),
    "REF5050": Reference(
        name="REF5050", maker="Texas Instruments",
        kind="5.000 V precision series reference, 0.05 %",
        vout_v=5.0, dropout_v=0.2, en_v=0.72e-6, iout_a=0.010,
        cout_min_f=1e-6, cout_max_f=50e-6, c_nr_f=1e-6, r_nr_ohm=1e3, nr_noise_ratio=2.5,
        datasheet="TI SBOS410, REF50xx, Electrical Characteristics",
        sources={
            "vout_v": "output voltage 5.000 V, initial accuracy ±0.05 %",
            "dropout_v": "dropout voltage, ≈0.2 V",
            "en_v": "derived: 0.1–10 Hz noise 3 µV p-p/V × 5 V = 15 µV p-p "
                    "(÷6.6 → 2.3 µV RMS over ≈10 Hz) taken as white",
            "iout_a": "output current, ±10 mA",
            "cout_min_f": "Electrical Characteristics are specified with C_L = 1 µF; the "
                          "application section (load capacitance) gives 1 µF to 50 µF for "
                          "stability (upper bound to be checked against the current revision)",
            "cout_max_f": "see cout_min_f",
            "pins": "SO-8: pin 2 VIN, 4 GND, 5 TRIM/NR (trim and noise reduction), 6 VOUT; "
                    "pins 3 (TEMP), 1/8 (DNC) and 7 (NC) are not used",
            "c_nr_f": "application section (bandgap noise reduction): 1 µF from TRIM/NR to GND",
            "r_nr_ohm": "derived, not a datasheet figure: the trim network of the data sheet "
                        "(470 kΩ from a pot across VOUT for about ±15 mV) implies an internal "
                        "resistance of the order of 1 kΩ at TRIM/NR, so 1 µF filters the "
                        "bandgap above ≈160 Hz and leaves the 0.1–10 Hz figure almost as it is",
            "nr_noise_ratio": "NOT confirmed in the data sheet text available here: a 1 µF "
                              "capacitor at TRIM/NR is reported to cut the total output noise "
                              "by about 2.5× (secondary source, an application article on "
                              "references with NR pins); the band 0.1 Hz–10 kHz is assumed",
        }),
    "BAV199": DiodePair(
        name="BAV199", maker="Nexperia",
        kind="low-leakage double diode, series pair, SOT23",
        is_a=1e-12, n=1.6, rs_ohm=2.0, cj0_f=2e-12, bv_v=85.0, vr_max_v=75.0,
        if_max_a=0.160, ifsm_1ms_a=1.0, ir_typ_a=3e-12, ir_max_a=5e-9, ir_at_v=75.0,
        datasheet="Nexperia (NXP) BAV199 product data sheet, 2001 Oct 12, Limiting values "
                  "and Electrical characteristics (Tj = 25 °C)",
        sources={
            "pins": "pin 1 anode (D1), pin 2 cathode (D2), pin 3 cathode of D1 and anode of D2",
            "vr_max_v": "continuous reverse voltage, max. 75 V (repetitive peak 85 V)",
            "bv_v": "repetitive peak reverse voltage 85 V, taken as breakdown",
            "if_max_a": "continuous forward current, single diode loaded, 160 mA",
            "ifsm_1ms_a": "non-repetitive peak forward current, tp = 1 ms, 1 A",
            "ir_typ_a": "features: low leakage current, typ. 3 pA",
            "ir_max_a": "reverse current at VR = 75 V, max. 5 nA (Infineon BAV199 "
                        "data sheet, 2004: max. 5 nA at 75 V)",
            "cj0_f": "diode capacitance at VR = 0 V, f = 1 MHz, typ. 2 pF",
            "is_a": "derived: with n = 1.6 and rs = 2 Ω the junction gives VF = 0.86 V at "
                    "1 mA and 0.97 V at 10 mA (ngspice .dc), under the data sheet's maxima of 900 mV "
                    "and 1000 mV",
        }),
}

#: The role each library part plays on the board by default.
ROLES = {
    "force_buffer": "OPA140",
    "bridge_amp": "AD8429",
    "opamp": "OPA192",
    "reference": "REF5050",
    "diode": "BAV199",
}

_KINDS: dict[str, type] = {"force_buffer": OpAmp, "bridge_amp": InAmp, "opamp": OpAmp,
          "reference": Reference, "diode": DiodePair}


def part(role: str, name: str) -> Part:
    """The library part ``name`` for ``role``; a ParameterError for an unknown
    part or one of the wrong kind.

    >>> part("bridge_amp", "AD8429").gain_k_ohm
    6000.0
    >>> part("bridge_amp", "OPA140")
    Traceback (most recent call last):
        ...
    circuitgen.core.errors.ParameterError: parts.bridge_amp = 'OPA140': must be one of AD8429
    """
    p = PARTS.get(name)
    want = _KINDS[role]
    if p is None or not isinstance(p, want):
        ok = sorted(k for k, v in PARTS.items() if isinstance(v, want))
        raise ParameterError(f"parts.{role}", repr(name),
                             f"must be one of {', '.join(ok)}")
    return p



def amplifier(name: str) -> OpAmp | InAmp:
    """The library op-amp or in-amp ``name`` (its swing, its pins); a
    TypeError for a part of another kind, a KeyError for one not in the
    library."""
    p = PARTS[name]
    if not isinstance(p, (OpAmp, InAmp)):
        raise TypeError(f"{name} is not an amplifier")
    return p

@dataclass(frozen=True)
class InputRating:
    """The input limits of an amplifier that protection is designed to: the
    absolute maximum voltage of an input pin beyond each rail and the current
    allowed into the pin once it is beyond, the linear common-mode range
    (headroom to each rail) and the maximum input bias current."""

    beyond_rail_v: float       # abs. max: (V−) − x … (V+) + x, V
    current_max_a: float       # abs. max input current when beyond that, A
    cm_below_pos_v: float      # common-mode range up to (V+) − this, V
    cm_below_neg_v: float      # common-mode range down to (V−) − this, V
    ib_max_a: float            # input bias current, max. at 25 °C, A
    sources: dict[str, str] = field(default_factory=dict)


#: Input ratings of the force-sensor buffer parts (input protection, issue 9).
INPUT_RATINGS: dict[str, InputRating] = {
    "OPA140": InputRating(
        beyond_rail_v=0.5, current_max_a=10e-3, cm_below_pos_v=3.5, cm_below_neg_v=0.1,
        ib_max_a=10e-12,
        sources={
            "beyond_rail_v": "TI SBOS498, Absolute Maximum Ratings, signal input terminals: "
                             "(V−) − 0.5 V to (V+) + 0.5 V",
            "current_max_a": "SBOS498, Absolute Maximum Ratings note: input terminals are "
                             "diode-clamped to the supply rails; input signals that can swing "
                             "more than 0.5 V beyond the rails must be current limited to 10 mA "
                             "or less (Electrical Overstress: 'limit the input current to 10 mA')",
            "cm_below_pos_v": "SBOS498, Electrical Characteristics, common-mode voltage range "
                              "(V−) − 0.1 V to (V+) − 3.5 V (from the data sheet table; not "
                              "confirmed by the search here, which found the text 'for VS less "
                              "than ±3.5 V the common-mode input range does not include "
                              "midsupply', consistent with (V+) − 3.5 V)",
            "cm_below_neg_v": "see cm_below_pos_v",
            "ib_max_a": "SBOS498, input bias current ±10 pA max. at 25 °C (±3 nA max. over "
                        "−40 °C to 125 °C, TI E2E answer on OPA140 I_B vs temperature)",
        }),
}



@dataclass(frozen=True)
class SupplyRating:
    """The absolute maximum supply of a part, as its datasheet states it:
    ``limit_v`` across ``span`` — "(V+) − (V−)" (the whole supply), "±" (each
    rail from ground) or "VIN − GND" (a reference's input, on the positive
    rail). A board on ± ``supply_v`` rails puts the part at or past it when
    ``supply_v`` ≥ ``max_rail_v``."""

    limit_v: float
    span: str
    source: str

    @property
    def max_rail_v(self) -> float:
        """The ± rail at which the part reaches its rating, V."""
        return self.limit_v / 2 if self.span == "(V+) − (V−)" else self.limit_v

    @property
    def text(self) -> str:
        """``±18 V``, ``40 V (V+) − (V−)``, ``18 V VIN − GND``."""
        return f"±{self.limit_v:g} V" if self.span == "±" else f"{self.limit_v:g} V {self.span}"


#: Absolute maximum supplies of the library's parts (issue 19: a supply at or
#: past one of them is refused, model.design.validate).
SUPPLY_RATINGS: dict[str, SupplyRating] = {
    "OPA140": SupplyRating(40.0, "(V+) − (V−)",
                           "TI SBOS498, Absolute Maximum Ratings: supply voltage 40 V "
                           "(±20 V)"),
    "OPA192": SupplyRating(40.0, "(V+) − (V−)",
                           "TI SBOS620, Absolute Maximum Ratings: supply voltage, "
                           "VS = (V+) − (V−), 40 V"),
    "AD8429": SupplyRating(18.0, "±",
                           "ADI AD8429 Rev. 0, Absolute Maximum Ratings: supply voltage ±18 V"),
    "REF5050": SupplyRating(18.0, "VIN − GND",
                            "TI SBOS410, Absolute Maximum Ratings: input voltage +18 V"),
    "BAV199": SupplyRating(75.0, "(V+) − (V−)",
                           "Nexperia BAV199, Limiting values: continuous reverse voltage 75 V "
                           "(the FSENSE clamp sits across VCC–VEE: one diode holds the whole "
                           "span when the node is at a rail)"),
}
