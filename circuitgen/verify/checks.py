"""A check and the result of a verification, which saves and loads itself
(``verify.json``) so that the report draws the object verify made.

A check's group, name and unit come from the figures' vocabulary
(:mod:`circuitgen.model.figures`) by its id:

>>> res = VerifyResult(digest="d")
>>> c = res.add("loop.bandwidth_hz", 2095.0, 1800.0, kind="min")
>>> c.group, c.name, c.unit
('closed loop', 'closed-loop −3 dB bandwidth (ngspice)', 'Hz')
>>> again = VerifyResult.from_json(res.to_json())
>>> again["loop.bandwidth_hz"].status, again.passed, again.digest
('PASS', True, 'd')
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from circuitgen.model.design import Design
from circuitgen.model.figures import check_figure

__all__ = ["Check", "VerifyResult", "realization_limit_pct"]


@dataclass
class Check:
    """One verified figure: ``id`` is stable (``loop.bandwidth_hz``), ``name``
    is for people. ``kind``: 'max' (value ≤ limit), 'min' (value ≥ limit)
    or 'info' (shown, never fails)."""

    id: str
    group: str
    name: str
    value: float
    limit: float
    unit: str
    kind: str = "max"
    reference: float | None = None
    why: str = ""

    def __post_init__(self) -> None:
        self.value = float(np.real(self.value))
        self.limit = float(self.limit)
        if self.reference is not None:
            self.reference = float(np.real(self.reference))

    @property
    def passed(self) -> bool:
        """True for an INFO row; otherwise whether the value keeps its limit
        (a value that is not finite never does)."""
        if self.kind == "info":
            return True
        if not math.isfinite(self.value):
            return False
        return self.value <= self.limit if self.kind == "max" else self.value >= self.limit

    @property
    def status(self) -> str:
        """``PASS``, ``FAIL`` or ``INFO``."""
        return "INFO" if self.kind == "info" else ("PASS" if self.passed else "FAIL")

    def as_dict(self) -> dict[str, Any]:
        """The check as verify.json holds it (with its status)."""
        d = asdict(self)
        d["status"] = self.status
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Check:
        """A check back from :meth:`as_dict` (its status is derived again)."""
        def num(key: str) -> float:           # verify.json writes NaN as NaN, or null
            v = d.get(key)
            return math.nan if v is None else float(v)
        return cls(id=d["id"], group=d["group"], name=d["name"], value=num("value"),
                   limit=num("limit"), unit=d.get("unit", ""), kind=d.get("kind", "max"),
                   reference=d.get("reference"), why=d.get("why", ""))


@dataclass
class VerifyResult:
    """Every check of a verification, its figures, its timing, and the
    digest of the netlists it proved."""

    checks: list[Check] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, Any] = field(default_factory=dict)
    digest: str = ""
    design: str = ""

    @property
    def passed(self) -> bool:
        """Whether every check passes."""
        return all(c.passed for c in self.checks)

    def add(self, check_id: str, value: float, limit: float, *, kind: str | None = None,
            reference: float | None = None, why: str = "", **fields: Any) -> Check:
        """Add the check ``check_id``: its group, name and unit from the
        figures' vocabulary, the name's template filled with ``fields``;
        ``kind`` overrides the vocabulary's. A KeyError for an id not in the
        vocabulary (or no check's), a ValueError for an id twice."""
        f = check_figure(check_id)
        c = Check(check_id, f.group, f.name(**fields), value, limit, f.unit, kind or f.kind,
                  reference, why)
        if any(x.id == c.id for x in self.checks):
            raise ValueError(f"duplicate check id {c.id}")
        self.checks.append(c)
        return c

    def __getitem__(self, check_id: str) -> Check:
        for c in self.checks:
            if c.id == check_id:
                return c
        raise KeyError(check_id)

    def __contains__(self, check_id: object) -> bool:
        return any(c.id == check_id for c in self.checks)

    @property
    def failed(self) -> list[Check]:
        """The checks that fail."""
        return [c for c in self.checks if not c.passed]

    def to_json(self) -> str:
        """verify.json's text."""
        record = {"design": self.design, "digest": self.digest, "passed": self.passed,
                  "checks": [c.as_dict() for c in self.checks], "figures": self.figures,
                  "timing": self.timing}
        return json.dumps(record, indent=2, ensure_ascii=False, default=_jsonable) + "\n"

    @classmethod
    def from_json(cls, text: str) -> VerifyResult:
        """A result back from verify.json's text."""
        rec = json.loads(text)
        return cls([Check.from_dict(c) for c in rec["checks"]], rec.get("figures", {}),
                   rec.get("timing", {}), rec.get("digest", ""), rec.get("design", ""))

    def save(self, path: str | Path) -> Path:
        """Write verify.json to ``path`` (a build folder's writer uses
        :meth:`to_json` with its other files, all or nothing)."""
        p = Path(path)
        p.write_text(self.to_json(), encoding="utf-8")
        return p

    @classmethod
    def load(cls, path: str | Path) -> VerifyResult:
        """Read a verify.json."""
        return cls.from_json(Path(path).read_text(encoding="utf-8"))


def _jsonable(o: Any) -> Any:
    a = np.asarray(o)
    return float(np.real(a)) if a.ndim == 0 else np.real(a).tolist()


def realization_limit_pct(design: Design) -> float:
    """% within which α, f_c and the gains are realized: 1 % with E96 (the
    build's promise), 3 % with E24 (its steps are four times coarser)."""
    return 1.0 if design.board.resistor_series.upper() == "E96" else 3.0
