"""Simulation results as objects, saved beside the netlists they came from.

* frequency responses: python-control ``FrequencyResponseData`` (SISO), SI
  units (a response to displacement is per metre);
* time traces: :class:`Trace`, time in s and named signals (V, or m for
  displacements);
* noise: :class:`Spectrum`, density per √Hz (V or m), the integrated total
  and the per-component RMS contributions;
* the DC operating point: node voltages in V.

``Results.save`` writes one ``results.npz`` (arrays) with a JSON header
(names, units, the digest of the netlists); ``Results.load`` reads it back.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitgen.io.folder import RESULTS_FILE

__all__ = ["Trace", "Spectrum", "Results", "RESULTS_FILE", "response_hz", "response_complex"]



def response_hz(frd: Any) -> NDArray[np.float64]:
    """Frequencies of a FrequencyResponseData in Hz."""
    return np.asarray(frd.omega) / (2 * np.pi)


def response_complex(frd: Any) -> NDArray[np.complex128]:
    """The complex response of a SISO FrequencyResponseData."""
    return np.asarray(frd.complex).reshape(-1)


@dataclass
class Trace:
    """A transient result: ``t`` in s and signals by name."""

    t: NDArray[np.float64]
    signals: dict[str, NDArray[np.float64]]
    units: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.signals[name]


@dataclass
class Spectrum:
    """A noise result: ``f`` in Hz, ``density`` per √Hz at the output,
    ``total`` RMS over the band, ``contributions`` {reference: RMS}."""

    f: NDArray[np.float64]
    density: NDArray[np.float64]
    unit: str
    total: float = float("nan")
    contributions: dict[str, float] = field(default_factory=dict)
    #: {bench device or board reference (with per-device output): density}
    devices: dict[str, NDArray[np.float64]] = field(default_factory=dict)


@dataclass
class Results:
    """Everything one ``simulate`` produced, by name."""

    responses: dict[str, Any] = field(default_factory=dict)
    traces: dict[str, Trace] = field(default_factory=dict)
    spectra: dict[str, Spectrum] = field(default_factory=dict)
    op: dict[str, float] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    digest: str = ""
    decks: list[str] = field(default_factory=list)
    timing: dict[str, Any] = field(default_factory=dict)
    #: {deck name: why} of the decks ngspice failed on: their figures are
    #: missing, and the checks that need them fail by name (<group>.evaluation)
    failed: dict[str, str] = field(default_factory=dict)

    def add_response(self, name: str, f_hz: ArrayLike, h: ArrayLike, unit: str) -> None:
        """Keep a response (a python-control FrequencyResponseData) by name."""
        import control                      # heavy: imported when results are made
        self.responses[name] = control.frd(np.asarray(h, dtype=complex),
                                           2 * np.pi * np.asarray(f_hz, dtype=float))
        self.units[name] = unit

    def to_bytes(self) -> bytes:
        """results.npz's bytes (arrays; the header is JSON inside it)."""
        arrays: dict[str, NDArray[Any]] = {}
        responses: list[str] = []
        traces: dict[str, Any] = {}
        spectra: dict[str, Any] = {}
        head = {"digest": self.digest, "decks": self.decks, "timing": self.timing,
                "failed": self.failed,
                "units": self.units, "op": self.op, "responses": responses,
                "traces": traces, "spectra": spectra}
        for k, frd in self.responses.items():
            arrays[f"r.{k}.f"] = response_hz(frd)
            arrays[f"r.{k}.h"] = response_complex(frd)
            responses.append(k)
        for k, tr in self.traces.items():
            arrays[f"t.{k}.t"] = tr.t
            for s, v in tr.signals.items():
                arrays[f"t.{k}.s.{s}"] = v
            traces[k] = {"signals": list(tr.signals), "units": tr.units}
        for k, sp in self.spectra.items():
            arrays[f"n.{k}.f"] = sp.f
            arrays[f"n.{k}.d"] = sp.density
            for dev, v in sp.devices.items():
                arrays[f"n.{k}.dev.{dev}"] = v
            spectra[k] = {"unit": sp.unit, "total": sp.total,
                                  "contributions": sp.contributions, "devices": list(sp.devices)}
        arrays["header"] = np.frombuffer(json.dumps(head).encode("utf-8"), dtype=np.uint8)
        buf = io.BytesIO()
        # not compressed: deflate saves a fifth of the 2.6 MB (mostly noise
        # floats) for 0.1–0.2 s, a tenth of a verify
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        return buf.getvalue()

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz)."""
        p = Path(path)
        p.write_bytes(self.to_bytes())
        return p

    @classmethod
    def load(cls, path: str | Path) -> Results:
        """Read a results.npz."""
        with np.load(path, allow_pickle=False) as z:
            head = json.loads(bytes(z["header"]).decode("utf-8"))
            res = cls(op=head["op"], digest=head["digest"], decks=head["decks"],
                      timing=head["timing"], failed=head.get("failed", {}))
            for k in head["responses"]:
                res.add_response(k, z[f"r.{k}.f"], z[f"r.{k}.h"], head["units"][k])
            for k, meta in head["traces"].items():
                res.traces[k] = Trace(z[f"t.{k}.t"], {s: z[f"t.{k}.s.{s}"] for s in meta["signals"]},
                                      meta["units"])
            for k, meta in head["spectra"].items():
                res.spectra[k] = Spectrum(z[f"n.{k}.f"], z[f"n.{k}.d"], meta["unit"],
                                          meta["total"], meta["contributions"],
                                          {dv: z[f"n.{k}.dev.{dv}"] for dv in meta["devices"]})
        return res

    def response(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
        """(f in Hz, complex response) of a stored response."""
        frd = self.responses[name]
        return response_hz(frd), response_complex(frd)

