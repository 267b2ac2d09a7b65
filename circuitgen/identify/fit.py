"""Identification: the single-mode plant and the sensor sensitivities fitted
to a measured frequency response (``circuitgen identify FRF.csv``).

The CSV has a header row, a ``frequency_hz`` column and, for each measured
response, either ``<name>_re,<name>_im`` or ``<name>_db,<name>_deg``
columns. The responses, all from DRIVE (the HV amplifier's input):

============  ======================================  =====  ==========
name          output                                  unit   model
============  ======================================  =====  ==========
force         force-sensor voltage                    V/V    S_f·K·N(s)·G(s)·H(s)·P(s)
strain        bridge-amplifier output                 V/V    S_s·K·G(s)·H(s)
displacement  displacement, an independent sensor     m/V    K·G(s)·H(s)
============  ======================================  =====  ==========

with G = ω_p²/(s² + 2ζω_p s + ω_p²), N = (s² + 2ζω_p s + ω_z²)/ω_z² (Eqs.
15, 19–20), the HV amplifier's pole H = ω_a/(s + ω_a) and the force
buffer's high-pass P = s/(s + 1/(R C)) of the design (0.053 Hz; §4.2).
``force`` and one of the others are required. Without ``displacement`` the
DC gain K cannot be told from the sensitivities (only S·K is seen): K is
then the design's default and the sensitivities are S·K / K, which is all
the board depends on (g_L = 1/(S_s K), g_H = 1/(S_f K), Eq. 26).

The fit is :func:`scipy.optimize.least_squares` on the complex logarithm
of model / data, ln|model/data| and its phase in radians, every point of
every response weighted alike, over the logarithms of the parameters. The
residual is the RMS of those terms (0.02 is 2 % in magnitude or 20 mrad in
phase); each parameter's 1σ uncertainty comes from the Jacobian,
cov = s² (JᵀJ)⁻¹ with s² the residual variance. Data that cannot be fitted
is refused with :class:`IdentifyError`: missing or malformed columns, fewer
than :data:`MIN_POINTS` frequencies, frequencies not increasing, values
that are not finite, a fit that does not converge, a zero not below the
resonance, or a residual over :data:`MAX_RESIDUAL`.
"""

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from circuitgen.model.design import Design
from circuitgen.core.errors import CircuitgenError

__all__ = ["IdentifyError", "FRF", "Identified", "read_frf", "model_response", "fit_frf",
           "design_toml", "plot_png", "identify", "run_cli", "NAMES", "MIN_POINTS", "MAX_RESIDUAL"]

#: measured responses, in the order of the table above
NAMES = ("force", "strain", "displacement")
#: fewest frequencies accepted
MIN_POINTS = 20
#: largest accepted RMS residual of the complex log-response (≈ 10 % or 0.1 rad)
MAX_RESIDUAL = 0.1


class IdentifyError(CircuitgenError, ValueError):
    """The FRF cannot be read or fitted; the message says why, in one line."""


@dataclass(frozen=True)
class FRF:
    """A measured frequency response: ``f_hz`` and {name: complex array}."""

    f_hz: np.ndarray
    responses: dict


def _float(text, where):
    try:
        v = float(text)
    except ValueError:
        raise IdentifyError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise IdentifyError(f"{where}: {text!r} is not a finite number")
    return v


def read_frf(path):
    """Read a measured FRF from a CSV file (format: module docstring).

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    FRF

    Raises
    ------
    IdentifyError
        Naming the file and the first problem found.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise IdentifyError(f"{path}: cannot be read ({exc})") from None
    if not rows:
        raise IdentifyError(f"{path}: empty, a header row is needed")
    head = [h.strip().lower() for h in rows[0]]
    if "frequency_hz" not in head:
        raise IdentifyError(f"{path}: no frequency_hz column in the header")
    if len(set(head)) != len(head):
        raise IdentifyError(f"{path}: a column is named twice in the header")
    known = {"frequency_hz"} | {f"{n}_{p}" for n in NAMES for p in ("re", "im", "db", "deg")}
    for h in head:
        if h not in known:
            raise IdentifyError(f"{path}: unknown column {h!r}; expected frequency_hz and "
                                "<name>_re,<name>_im or <name>_db,<name>_deg for "
                                f"{', '.join(NAMES)}")
    forms = {}
    for n in NAMES:
        ri = {f"{n}_re", f"{n}_im"} & set(head)
        dd = {f"{n}_db", f"{n}_deg"} & set(head)
        if ri and dd:
            raise IdentifyError(f"{path}: {n} is given both as re/im and as dB/deg")
        for got, pair in ((ri, ("re", "im")), (dd, ("db", "deg"))):
            if got and len(got) == 1:
                have = next(iter(got))
                raise IdentifyError(f"{path}: {have} without {n}_"
                                    f"{pair[1] if have.endswith(pair[0]) else pair[0]}")
            if got:
                forms[n] = pair
    if "force" not in forms:
        raise IdentifyError(f"{path}: the force response is required (force_re,force_im or "
                            "force_db,force_deg)")
    if not {"strain", "displacement"} & set(forms):
        raise IdentifyError(f"{path}: strain or displacement is required beside force")
    data = rows[1:]
    if len(data) < MIN_POINTS:
        raise IdentifyError(f"{path}: {len(data)} frequencies, at least {MIN_POINTS} needed")
    col = {h: i for i, h in enumerate(head)}
    vals = np.empty((len(data), len(head)))
    for k, r in enumerate(data, start=2):
        if len(r) != len(head):
            raise IdentifyError(f"{path}: line {k} has {len(r)} fields, the header {len(head)}")
        for j, h in enumerate(head):
            vals[k - 2, j] = _float(r[j].strip(), f"{path}: line {k}, {h}")
    f = vals[:, col["frequency_hz"]]
    if not np.all(f > 0):
        raise IdentifyError(f"{path}: frequency_hz must be > 0")
    bad = np.nonzero(np.diff(f) <= 0)[0]
    if bad.size:
        raise IdentifyError(f"{path}: frequency_hz is not increasing at line {bad[0] + 3} "
                            f"({f[bad[0] + 1]:g} Hz after {f[bad[0]]:g} Hz)")
    resp = {}
    for n, (a, b) in forms.items():
        x, y = vals[:, col[f"{n}_{a}"]], vals[:, col[f"{n}_{b}"]]
        h = x + 1j * y if a == "re" else 10 ** (x / 20) * np.exp(1j * np.radians(y))
        if np.any(h == 0):
            raise IdentifyError(f"{path}: {n} is zero at a frequency; its logarithm is needed")
        resp[n] = h
    return FRF(f, resp)


def _w(f):
    return 2 * math.pi * f


def model_response(f_hz, name, p, f_hp_hz):
    """One response of the model at ``f_hz``.

    Parameters
    ----------
    f_hz : array_like
        Frequencies, Hz.
    name : {'force', 'strain', 'displacement'}
    p : dict
        ``resonance_hz``, ``zero_hz``, ``damping_ratio``, ``hv_bandwidth_hz``,
        ``dc_gain_m_per_v`` and, for the sensors, ``force_v_per_m`` and
        ``strain_v_per_m``.
    f_hp_hz : float
        The force buffer's high-pass, Hz.

    Returns
    -------
    numpy.ndarray
        Complex response (V/V for the sensors, m/V for the displacement).
    """
    s = 1j * _w(np.asarray(f_hz, dtype=float))
    wp, wz, z = _w(p["resonance_hz"]), _w(p["zero_hz"]), p["damping_ratio"]
    g = wp ** 2 / (s ** 2 + 2 * z * wp * s + wp ** 2)
    g = g * p["dc_gain_m_per_v"] / (1 + s / _w(p["hv_bandwidth_hz"]))
    if name == "displacement":
        return g
    if name == "strain":
        return p["strain_v_per_m"] * g
    n = (s ** 2 + 2 * z * wp * s + wz ** 2) / wz ** 2
    return p["force_v_per_m"] * n * g * s / (s + _w(f_hp_hz))


@dataclass(frozen=True)
class Identified:
    """The fitted plant and sensors.

    Attributes
    ----------
    params : dict
        Fitted values (SI): ``resonance_hz``, ``zero_hz``, ``damping_ratio``,
        ``hv_bandwidth_hz``, ``dc_gain_m_per_v``, ``force_v_per_m``,
        ``strain_v_per_m``.
    rel_sigma : dict
        Each fitted parameter's 1σ uncertainty relative to its value;
        parameters not fitted (the DC gain without displacement data, the
        strain sensitivity without strain data) are absent.
    residual : float
        RMS of the complex log residual over every point and response.
    residuals : dict
        The same per response.
    frf : FRF
        The data.
    f_hp_hz : float
        The force buffer's high-pass used, Hz.
    """

    params: dict
    rel_sigma: dict
    residual: float
    residuals: dict
    frf: FRF = field(repr=False)
    f_hp_hz: float = 0.0


_ORDER = ("resonance_hz", "zero_hz", "damping_ratio", "hv_bandwidth_hz", "force_v_per_m",
          "strain_v_per_m", "dc_gain_m_per_v")


def _start(frf, base):
    """Starting values read off the data: the peak, the force's notch, the
    low-frequency levels."""
    f = frf.f_hz
    ref = frf.responses.get("displacement", frf.responses.get("strain"))
    mag = np.abs(ref)
    i = int(np.argmax(mag))
    fp = float(f[i])
    fm = np.abs(frf.responses["force"])
    below = f < fp
    fz = float(f[below][np.argmin(fm[below])]) if np.count_nonzero(below) > 2 else 0.5 * fp
    fz = min(fz, 0.9 * fp)
    # half-power width of the peak
    half = mag >= mag[i] / math.sqrt(2)
    j0, j1 = i, i
    while j0 > 0 and half[j0 - 1]:
        j0 -= 1
    while j1 < len(f) - 1 and half[j1 + 1]:
        j1 += 1
    zeta = min(max((f[j1] - f[j0]) / (2 * fp), 1e-3), 0.3) if j1 > j0 else 0.01
    p = {"resonance_hz": fp, "zero_hz": fz, "damping_ratio": zeta,
         "hv_bandwidth_hz": base.plant.hv_bandwidth_hz,
         "dc_gain_m_per_v": base.plant.dc_gain_m_per_v,
         "force_v_per_m": 1.0, "strain_v_per_m": 1.0}
    if "displacement" in frf.responses:
        low = f < 0.3 * fz
        h = frf.responses["displacement"][low] if low.any() else frf.responses["displacement"][:1]
        p["dc_gain_m_per_v"] = float(np.median(np.abs(h)))
    for name, key in (("force", "force_v_per_m"), ("strain", "strain_v_per_m")):
        if name in frf.responses:
            m = np.abs(model_response(f, name, p, base.f_hp_hz))
            p[key] = float(np.median(np.abs(frf.responses[name]) / m))
    return p


def fit_frf(frf, base=None):
    """Fit the model to a measured FRF.

    Parameters
    ----------
    frf : FRF
    base : circuitgen.design.Design, optional
        Supplies the force buffer's high-pass and, without displacement
        data, the DC gain (default: the built-in design).

    Returns
    -------
    Identified

    Raises
    ------
    IdentifyError
        If the fit does not converge, puts the zero at or above the
        resonance, or leaves a residual over :data:`MAX_RESIDUAL`.
    """
    from scipy.optimize import least_squares

    base = Design() if base is None else base
    names = [n for n in NAMES if n in frf.responses]
    free = ["resonance_hz", "zero_hz", "damping_ratio", "hv_bandwidth_hz", "force_v_per_m"]
    if "strain" in names:
        free.append("strain_v_per_m")
    if "displacement" in names:
        free.append("dc_gain_m_per_v")
    p0 = _start(frf, base)
    data = {n: frf.responses[n] for n in names}

    def unpack(x):
        p = dict(p0)
        p.update({k: math.exp(v) for k, v in zip(free, x)})
        return p

    def resid(x):
        p = unpack(x)
        out = []
        for n in names:
            q = model_response(frf.f_hz, n, p, base.f_hp_hz) / data[n]
            out += [np.log(np.abs(q)), np.angle(q)]
        return np.concatenate(out)

    best = None
    for zscale in (1.0, 0.3, 3.0):
        x0 = np.array([math.log(p0[k] * (zscale if k == "damping_ratio" else 1.0))
                       for k in free])
        try:
            r = least_squares(resid, x0, method="lm", xtol=1e-12, ftol=1e-12, max_nfev=4000)
        except (ValueError, FloatingPointError) as exc:
            raise IdentifyError(f"the fit failed: {exc}") from None
        if r.success and np.all(np.isfinite(r.fun)) and (best is None or r.cost < best.cost):
            best = r
    if best is None:
        raise IdentifyError("the fit did not converge (is the resonance inside the data?)")
    p = unpack(best.x)
    m, n = best.fun.size, len(free)
    rms = float(np.sqrt(np.mean(best.fun ** 2)))
    per = {}
    k = 0
    for name in names:
        seg = best.fun[k:k + 2 * frf.f_hz.size]
        per[name] = float(np.sqrt(np.mean(seg ** 2)))
        k += seg.size
    if not p["zero_hz"] < p["resonance_hz"]:
        raise IdentifyError(f"the fitted zero ({p['zero_hz']:.4g} Hz) is not below the "
                            f"resonance ({p['resonance_hz']:.4g} Hz): not a collocated force "
                            "sensor response")
    if rms > MAX_RESIDUAL:
        raise IdentifyError(f"the fit leaves a residual of {rms:.3g} (limit {MAX_RESIDUAL:g}): "
                            "the data is not a single mode with this HV amplifier pole")
    j = best.jac
    s2 = 2 * best.cost / max(m - n, 1)
    cov = np.linalg.pinv(j.T @ j) * s2
    sig = {key: float(math.sqrt(max(cov[i, i], 0.0))) for i, key in enumerate(free)}
    return Identified(p, sig, rms, per, frf, base.f_hp_hz)


def design_toml(ident, source=""):
    """The design file of an identified stage: only keys that
    :func:`circuitgen.design.design_from_dict` accepts (no ``alpha``: the
    build computes the root-locus optimum of this plant)."""
    p, sg = ident.params, ident.rel_sigma

    def unc(key):
        return f"± {100 * sg[key]:.2g} % (1σ)" if key in sg else "not fitted: the default"
    lines = [f"# circuitgen identify{' ' + source if source else ''}: fitted to "
             f"{', '.join(ident.frf.responses)} at {ident.frf.f_hz.size} frequencies "
             f"({ident.frf.f_hz[0]:g} Hz to {ident.frf.f_hz[-1]:g} Hz)",
             f"# residual {ident.residual:.3g} RMS of the complex log-response ("
             + ", ".join(f"{k} {v:.3g}" for k, v in ident.residuals.items()) + ")",
             "# alpha is left out: circuitgen build takes this plant's root-locus optimum", "",
             "[plant]"]
    for key in ("resonance_hz", "zero_hz", "damping_ratio", "dc_gain_m_per_v",
                "hv_bandwidth_hz"):
        lines.append(f"{key} = {p[key]:.6g}  # {unc(key)}")
    lines += ["", "[force]", f"sensitivity_v_per_m = {p['force_v_per_m']:.6g}  "
              f"# {unc('force_v_per_m')}"]
    if "strain" in ident.frf.responses:
        lines += ["", "[strain]", f"sensitivity_v_per_m = {p['strain_v_per_m']:.6g}  "
                  f"# {unc('strain_v_per_m')}"]
    return "\n".join(lines) + "\n"


def plot_png(ident):
    """PNG bytes: magnitude and phase of each response, data against fit."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(ident.frf.responses)
    fig = Figure(figsize=(4.0 * len(names), 6.0), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, len(names), squeeze=False, sharex=True)
    f = ident.frf.f_hz
    ff = np.logspace(math.log10(f[0]), math.log10(f[-1]), 800)
    for k, n in enumerate(names):
        h = ident.frf.responses[n]
        m = model_response(ff, n, ident.params, ident.f_hp_hz)
        a, b = axes[0, k], axes[1, k]
        a.loglog(f, np.abs(h), ".", ms=3, label="data")
        a.loglog(ff, np.abs(m), "-", lw=1.2, label="fit")
        b.semilogx(f, np.degrees(np.angle(h)), ".", ms=3)
        b.semilogx(ff, np.degrees(np.angle(m)), "-", lw=1.2)
        a.set_title(f"{n} (residual {ident.residuals[n]:.3g})", fontsize=10)
        a.set_ylabel("m/V" if n == "displacement" else "V/V")
        b.set_ylabel("phase (°)")
        b.set_xlabel("frequency (Hz)")
        a.legend(fontsize=8)
    p = ident.params
    fig.suptitle(f"identified: {p['resonance_hz']:.5g} Hz, zero {p['zero_hz']:.5g} Hz, "
                 f"ζ = {p['damping_ratio']:.3g}", fontsize=11)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.09, top=0.9, wspace=0.35, hspace=0.15)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()


def identify(csv_path, out_toml):
    """Read, fit, and write the design file and its PNG (``stage.toml``,
    ``stage.png`` beside it), both or neither.

    Parameters
    ----------
    csv_path, out_toml : str or pathlib.Path

    Returns
    -------
    Identified

    Raises
    ------
    IdentifyError
        Data that cannot be read or fitted; nothing is written.
    """
    import tomllib

    from circuitgen.model.design import design_from_dict, validate
    from circuitgen.core.errors import DesignFileError, ParameterError
    from circuitgen.core.atomic import write_atomic

    out = Path(out_toml)
    if out.suffix.lower() != ".toml":
        raise IdentifyError(f"--out {out}: the design file's name must end in .toml")
    ident = fit_frf(read_frf(csv_path))
    text = design_toml(ident, source=Path(csv_path).name)
    try:                                    # the file must build: check before writing
        validate(design_from_dict(tomllib.loads(text), origin=str(out)))
    except (DesignFileError, ParameterError) as exc:
        raise IdentifyError(f"the identified stage is not a valid design: {exc}") from None
    png = plot_png(ident)
    write_atomic(out.parent, {out.name: text, out.with_suffix(".png").name: png})
    return ident


_LABELS = {"resonance_hz": ("resonance", "Hz"), "zero_hz": ("zero", "Hz"),
           "damping_ratio": ("damping ratio", ""), "hv_bandwidth_hz": ("HV amplifier pole", "Hz"),
           "dc_gain_m_per_v": ("DC gain DRIVE → d", "m/V"),
           "force_v_per_m": ("force-sensor sensitivity", "V/m"),
           "strain_v_per_m": ("strain sensitivity", "V/m")}


def run_cli(csv_path, out_toml, stdout, stderr):
    """``circuitgen identify``: 0 written, 2 refused (one line on stderr)."""
    try:
        ident = identify(csv_path, out_toml)
    except IdentifyError as exc:
        print(f"circuitgen: error: {exc}", file=stderr)
        return 2
    print(f"identify: {csv_path}: {', '.join(ident.frf.responses)} at "
          f"{ident.frf.f_hz.size} frequencies; residual {ident.residual:.3g} RMS "
          "(complex log-response)", file=stdout)
    for key in _ORDER:
        name, unit = _LABELS[key]
        v = ident.params[key]
        if key in ident.rel_sigma:
            unc = f"± {100 * ident.rel_sigma[key]:.2g} %"
        elif key == "dc_gain_m_per_v":
            unc = "(not fitted without displacement data: the default)"
        else:
            unc = "(not fitted without strain data: the default)"
        print(f"  {name:<26} {v:12.6g} {unit:<4} {unc}", file=stdout)
    out = Path(out_toml)
    print(f"wrote {out} and {out.with_suffix('.png')}; build with: circuitgen build "
          f"--config {out}", file=stdout)
    return 0
