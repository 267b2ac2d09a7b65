"""Read ngspice raw files (``write`` in a ``.control`` block), binary or ASCII.

A raw file holds one plot: a header of ``Key: value`` lines, the list of
variables, then the data point by point (a complex plot stores every
variable as a pair of doubles).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["read_raw", "vector_key"]


def vector_key(name: str) -> str:
    """'v(x1.sg)' → 'x1.sg'; 'V(POS)' → 'pos'; other names lower-cased."""
    n = name.strip().lower()
    if n.startswith("v(") and n.endswith(")") and "," not in n:
        return n[2:-1]
    return n


def read_raw(path: str | Path) -> tuple[str, dict[str, NDArray[Any]]]:
    """(plot name, {vector: array}) of a raw file; complex plots give
    complex arrays."""
    with open(path, "rb") as fh:
        data = fh.read()
    head: dict[str, str] = {}
    names: list[str] = []
    pos = 0
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode("latin-1").rstrip("\r")
        pos = end + 1
        key, _, val = line.partition(":")
        key = key.strip().lower()
        if key == "variables":
            n = int(head["no. variables"])
            for _ in range(n):
                end = data.index(b"\n", pos)
                parts = data[pos:end].decode("latin-1").split()
                pos = end + 1
                names.append(parts[1])
            continue
        if key in ("binary", "values"):
            break
        head[key] = val.strip()
    nvar = int(head["no. variables"])
    npts = int(head["no. points"])
    is_complex = "complex" in head.get("flags", "").lower()
    if key == "binary":
        width = 2 if is_complex else 1
        arr = np.frombuffer(data, dtype="<f8", count=npts * nvar * width, offset=pos)
        arr = arr.reshape(npts, nvar, width)
        vals = arr[..., 0] + 1j * arr[..., 1] if is_complex else arr[..., 0]
    else:
        tok = data[pos:].decode("latin-1").split()
        vals = np.empty((npts, nvar), dtype=complex if is_complex else float)
        k = 0
        for i in range(npts):
            k += 1                                  # the point index
            for j in range(nvar):
                t = tok[k]
                k += 1
                if is_complex:
                    re, im = t.split(",")
                    vals[i, j] = complex(float(re), float(im))
                else:
                    vals[i, j] = float(t)
    return head.get("plotname", ""), {vector_key(n): vals[:, j].copy()
                                       for j, n in enumerate(names)}
