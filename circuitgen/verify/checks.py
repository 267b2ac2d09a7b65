"""A check and the result of a verification."""

import math
from dataclasses import asdict, dataclass, field

import numpy as np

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
    reference: float = None
    why: str = ""

    def __post_init__(self):
        self.value = float(np.real(self.value))
        self.limit = float(self.limit)
        if self.reference is not None:
            self.reference = float(np.real(self.reference))

    @property
    def passed(self):
        if self.kind == "info":
            return True
        if not math.isfinite(self.value):
            return False
        return self.value <= self.limit if self.kind == "max" else self.value >= self.limit

    @property
    def status(self):
        return "INFO" if self.kind == "info" else ("PASS" if self.passed else "FAIL")

    def as_dict(self):
        d = asdict(self)
        d["status"] = self.status
        return d


@dataclass
class VerifyResult:
    checks: list = field(default_factory=list)
    figures: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    digest: str = ""

    @property
    def passed(self):
        return all(c.passed for c in self.checks)

    def add(self, *args, **kw):
        c = Check(*args, **kw)
        if any(x.id == c.id for x in self.checks):
            raise ValueError(f"duplicate check id {c.id}")
        self.checks.append(c)
        return c

    def __getitem__(self, check_id):
        for c in self.checks:
            if c.id == check_id:
                return c
        raise KeyError(check_id)

    @property
    def failed(self):
        return [c for c in self.checks if not c.passed]


def realization_limit_pct(design):
    """% within which α, f_c and the gains are realized: 1 % with E96 (the
    build's promise), 3 % with E24 (its steps are four times coarser)."""
    return 1.0 if design.board.resistor_series.upper() == "E96" else 3.0
