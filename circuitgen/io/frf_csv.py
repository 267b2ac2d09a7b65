"""A measured frequency response as a CSV file (``circuitgen identify
FRF.csv``).

The CSV has a header row, a ``frequency_hz`` column and, for each measured
response, either ``<name>_re,<name>_im`` or ``<name>_db,<name>_deg``
columns, separated by ``,``, ``;`` (a ``;`` file may write decimal commas)
or tabs, in UTF-8 (a byte-order mark is accepted); the responses (``force``, ``strain``, ``displacement``, all from
DRIVE) and what they mean are :mod:`circuitgen.identify.fit`'s. ``force``
and one of the others are required. Data that cannot be read is refused
with :class:`~circuitgen.core.errors.IdentifyError` naming the file and the
first problem: missing or malformed columns, fewer than :data:`MIN_POINTS`
frequencies, frequencies not increasing, values that are not finite.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from circuitgen.core.errors import IdentifyError
from circuitgen.core.textfile import read_text

__all__ = ["FRF", "read_frf", "NAMES", "MIN_POINTS"]

#: measured responses, in the order of the table above
NAMES = ("force", "strain", "displacement")
#: fewest frequencies accepted
MIN_POINTS = 20


@dataclass(frozen=True)
class FRF:
    """A measured frequency response: ``f_hz`` and {name: complex array}."""

    f_hz: NDArray[np.float64]
    responses: dict[str, NDArray[np.complex128]]


def _float(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise IdentifyError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise IdentifyError(f"{where}: {text!r} is not a finite number")
    return v


def _delimiter(header: str) -> str:
    """The field separator of a CSV file from its header row: ',' or ';'
    (as a spreadsheet set to a decimal comma writes it) or a tab, whichever
    the header has most of."""
    return max((",", ";", "\t"), key=header.count)


def read_frf(path: str | Path) -> FRF:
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
        text = read_text(path, IdentifyError)
    except OSError as exc:
        raise IdentifyError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    lines = text.splitlines()
    delim = _delimiter(lines[0] if lines else "")
    rows = [r for r in csv.reader(lines, delimiter=delim) if r and any(c.strip() for c in r)]
    if delim == ";":                # a ';' file may write decimal commas: 1,5e3
        rows = [[c.replace(",", ".") for c in r] for r in rows]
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
    forms: dict[str, tuple[str, str]] = {}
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
    resp: dict[str, NDArray[np.complex128]] = {}
    for n, (kind_a, kind_b) in forms.items():
        x, y = vals[:, col[f"{n}_{kind_a}"]], vals[:, col[f"{n}_{kind_b}"]]
        resp_n = x + 1j * y if kind_a == "re" else 10 ** (x / 20) * np.exp(1j * np.radians(y))
        if np.any(resp_n == 0):
            raise IdentifyError(f"{path}: {n} is zero at a frequency; its logarithm is needed")
        resp[n] = resp_n
    return FRF(f, resp)
