"""Write examples/measured_frf.csv: the stage of examples/my_stage.toml as a
network analyser would measure it from DRIVE, for ``circuitgen identify``.

    .venv/bin/python scripts/make_example_frf.py

An independent path from circuitgen's own model: the stage's transfer
functions are built here with python-control from the file's numbers alone
(nothing of circuitgen is imported), evaluated at 240 frequencies from
10 Hz to 20 kHz, and given 1 % complex noise from a seeded generator (the
same seed gives the same file):

* displacement d/DRIVE = K · ω_p²/(s² + 2ζω_p s + ω_p²) · ω_a/(s + ω_a)
  (the single mode with the HV amplifier's pole), m/V;
* strain (bridge-amplifier output)/DRIVE = S_s · d/DRIVE, V/V (as dB and
  degrees, as many analysers export it);
* force (sensor voltage)/DRIVE = S_f · d/DRIVE · (s² + 2ζω_p s + ω_z²)/ω_z²
  · s/(s + ω_hp), ω_hp = 1/(R_b C) the force buffer's high-pass with the
  paper's 100 MΩ bias resistor and the file's sensor capacitance, V/V.

``circuitgen identify examples/measured_frf.csv`` fits these back (the
README's example; tests/test_examples.py runs it).
"""

import math
import tomllib
from pathlib import Path

import control
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
STAGE = ROOT / "examples" / "my_stage.toml"
OUT = ROOT / "examples" / "measured_frf.csv"
BIAS_OHM = 100e6            # the paper's force-buffer bias resistor (§4.2), the default
NOISE, SEED, POINTS = 0.01, 18, 240


def responses(stage: dict, f: np.ndarray) -> dict[str, np.ndarray]:
    """{name: complex response at f} of the stage described by ``stage``."""
    p, fs, ss = stage["plant"], stage["force"], stage["strain"]
    s = control.tf("s")
    wp, wz = 2 * math.pi * p["resonance_hz"], 2 * math.pi * p["zero_hz"]
    wa = 2 * math.pi * p["hv_bandwidth_hz"]
    z = p["damping_ratio"]
    d = p["dc_gain_m_per_v"] * wp ** 2 / (s ** 2 + 2 * z * wp * s + wp ** 2) * wa / (s + wa)
    w_hp = 1 / (BIAS_OHM * fs["capacitance_f"])
    force = (fs["sensitivity_v_per_m"] * d * (s ** 2 + 2 * z * wp * s + wz ** 2) / wz ** 2
             * s / (s + w_hp))
    strain = ss["sensitivity_v_per_m"] * d
    jw = 2j * math.pi * f
    return {name: np.array([complex(sys(x)) for x in jw])
            for name, sys in (("force", force), ("strain", strain), ("displacement", d))}


def main() -> None:
    stage = tomllib.loads(STAGE.read_text(encoding="utf-8"))
    f = np.logspace(1, math.log10(20e3), POINTS)
    rng = np.random.default_rng(SEED)
    cols, data = ["frequency_hz"], [f]
    for name, h in responses(stage, f).items():
        x = h * (1 + NOISE * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
        if name == "strain":
            cols += ["strain_db", "strain_deg"]
            data += [20 * np.log10(np.abs(x)), np.degrees(np.angle(x))]
        else:
            cols += [f"{name}_re", f"{name}_im"]
            data += [x.real, x.imag]
    rows = [",".join(cols)] + [",".join(f"{v:.8g}" for v in r) for r in np.column_stack(data)]
    OUT.write_text("\n".join(rows) + "\n", encoding="utf-8")
    print(f"wrote {OUT} ({POINTS} frequencies, {f[0]:g} Hz to {f[-1]:g} Hz, "
          f"{100 * NOISE:g} % noise, seed {SEED})")


if __name__ == "__main__":
    main()
