"""Read a build's ``channel.cir`` back into the :class:`~circuitgen.model.circuit.Circuit`
the generator uses, so that verify proves the netlist it is handed.

Each element line of the ``circuitgen_channel`` subcircuit becomes a
Component with the reference, nodes and value found in the file; its stage,
role, series and tolerance come from the component of the same reference in
``design.json`` (the design the board was built for). Components that are in
the file but not in the design are kept with role ``extra`` (a part a user
added, e.g. a resistor across a capacitor); their type letter is kept as
``kind``. :func:`differences` lists every component whose value, nodes or
part differ from the design.

A file that is not this board (no ``circuitgen_channel`` subcircuit, a port
missing, a key part of a stage absent, an element line that cannot be read,
a model that ``models.lib`` does not define) is a
:class:`~circuitgen.core.errors.ReadbackError`.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from circuitgen.analysis.realized import Realized
from circuitgen.core.errors import BuildFolderError, ReadbackError
from circuitgen.core.textfile import read_text
from circuitgen.core.units import parse_value, short
from circuitgen.io.design_file import design_from_dict
from circuitgen.io.folder import CHANNEL_FILE, DESIGN_FILE, MODELS_FILE
from circuitgen.io.spice import CHANNEL
from circuitgen.model.circuit import BASE_PORTS, PORTS, Circuit, Component
from circuitgen.model.design import Design, validate
from circuitgen.model.parts import PARTS
from circuitgen.model.roles import KEY_ROLES
from circuitgen.synth.channel import realized_as_designed

__all__ = ["parse_channel", "ACCEPTED_LINES", "model_names", "differences", "Difference", "BuiltBoard",
           "read_build", "digest_of", "design_circuit"]

#: a component record of design.json
Record = Mapping[str, Any]


#: the element lines the subcircuit may hold, as a refusal says them
ACCEPTED_LINES = ("accepted: 'Rname node node value [noisy=0|noisy=1]', 'Cname node node value' "
                  "(value a SPICE number > 0: 10k, 4.7n, 12.7kOhm), 'Xname node... model' (a "
                  "model of models.lib), comments (*) and dot lines")


def _numbered_lines(text: str) -> list[tuple[int, str]]:
    """(line number of its first line, line) of every logical line: '+'
    continuations joined, comments removed."""
    out: list[tuple[int, str]] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = re.split(r"\s;|\s\$\s|^;", raw, maxsplit=1)[0].rstrip()
        s = line.strip()
        if not s or s.startswith("*"):
            continue
        if s.startswith("+") and out:
            out[-1] = (out[-1][0], out[-1][1] + " " + s[1:].strip())
        else:
            out.append((number, s))
    return out


def _logical_lines(text: str) -> list[str]:
    """Lines with '+' continuations joined and comments removed."""
    return [s for _, s in _numbered_lines(text)]


def model_names(models_text: str) -> set[str]:
    """Names of the subcircuits a model library defines (lower case)."""
    return {ln.split()[1].lower() for ln in _logical_lines(models_text)
            if ln.lower().startswith(".subckt") and len(ln.split()) > 1}


def _subckt(lines: list[tuple[int, str]], path: str) -> tuple[tuple[str, ...],
                                                              list[tuple[int, str]]]:
    start = next((i for i, (_, ln) in enumerate(lines) if ln.lower().startswith(".subckt")
                  and len(ln.split()) > 1 and ln.split()[1].lower() == CHANNEL), None)
    if start is None:
        raise ReadbackError(f"{path}: no .subckt {CHANNEL} (not a circuitgen channel)")
    end = next((i for i in range(start + 1, len(lines))
                if lines[i][1].lower().startswith(".ends")), None)
    if end is None:
        raise ReadbackError(f"{path}: .subckt {CHANNEL} has no .ends")
    ports = tuple(lines[start][1].split()[2:])
    upper = [p.upper() for p in ports]
    missing = [p for p in BASE_PORTS if p not in upper]
    if missing:
        raise ReadbackError(f"{path}: subcircuit {CHANNEL} lacks the port(s) {', '.join(missing)}"
                            f" (has {' '.join(ports)}; needs {' '.join(BASE_PORTS)})")
    return tuple(PORTS[PORTS.index(p)] for p in upper if p in PORTS), lines[start + 1:end]


def _refuse(path: str, number: int, line: str, why: str) -> ReadbackError:
    """The one-line refusal of an element line: file, line, text, why and
    what is accepted."""
    return ReadbackError(f"{path}: line {number}: {line!r}: {why}; {ACCEPTED_LINES}")


def _passive(tok: list[str], path: str, number: int, line: str) -> tuple[float, bool]:
    """(value, noisy) of an R or C line 'Xname node node value [options]',
    or the refusal naming what is wrong with it."""
    letter = tok[0][0].upper()
    if len(tok) < 4:
        raise _refuse(path, number, line, f"{tok[0]}: expected '{tok[0]} node node value'")
    try:
        value = parse_value(tok[3])
    except ValueError:
        raise _refuse(path, number, line, f"{tok[0]}: value {tok[3]!r} is not a SPICE "
                      "number") from None
    if not value > 0:
        raise _refuse(path, number, line, f"{tok[0]}: value {tok[3]} must be > 0 "
                      f"({'ohm' if letter == 'R' else 'F'})")
    noisy = True
    for t in tok[4:]:
        if letter == "R" and t.lower() in ("noisy=0", "noisy=1"):
            noisy = t.lower() == "noisy=1"
            continue
        raise _refuse(path, number, line, f"{tok[0]}: {t!r} is not an option circuitgen "
                      "reads")
    return value, noisy


def _canon(node: str, ports: Sequence[str]) -> str:
    """Port names as the circuit spells them (SPICE is case-insensitive)."""
    up = node.upper()
    return up if up in ports else node


def parse_channel(text: str, records: Sequence[Record], models: set[str] | None = None,
                  path: str = CHANNEL_FILE) -> Circuit:
    """The Circuit of the ``circuitgen_channel`` subcircuit in ``text``.

    ``records`` are design.json's component records; ``models`` the set of
    model names of models.lib (checked when given). An element line that
    is not one of :data:`ACCEPTED_LINES` is a ReadbackError naming the
    file, the line and its text.
    """
    ports, body = _subckt(_numbered_lines(text), path)
    by_ref = {r["ref"].upper(): r for r in records}
    comps: list[Component] = []
    seen: set[str] = set()
    for number, ln in body:
        tok = ln.split()
        name = tok[0]
        letter = name[0].upper()
        if letter == ".":
            continue
        value: float | None
        part: str | None
        if letter in "RC":
            ref, kind = name.upper(), letter
            value, noisy = _passive(tok, path, number, ln)
            nodes = tuple(_canon(n, ports) for n in tok[1:3])
            part = None
        elif letter == "X":
            if len(tok) < 3:
                raise _refuse(path, number, ln, f"{name}: expected '{name} node... model'")
            ref, kind = name[1:].upper(), "U"
            nodes = tuple(_canon(n, ports) for n in tok[1:-1])
            part, value, noisy = tok[-1], None, True
            if models is not None and part.lower() not in models:
                raise _refuse(path, number, ln, f"{name} uses the model {part}, which "
                              "models.lib does not define")
        else:
            raise _refuse(path, number, ln, f"{name}: not an element line circuitgen reads")
        if ref in seen:
            raise _refuse(path, number, ln, f"{name} appears twice")
        seen.add(ref)
        rec = by_ref.get(ref)
        if rec is not None and rec["kind"] == kind:
            if kind == "U":
                found = str(part)
                part = next((p for p in PARTS if p.lower() == found.lower()), found)
            comps.append(Component(ref=rec["ref"], kind=kind, nodes=nodes, stage=rec["stage"],
                                   role=rec["role"], value=value, part=part,
                                   series=rec.get("series"), tolerance=rec.get("tolerance"),
                                   noisy=noisy))
        else:
            comps.append(Component(ref=ref, kind=kind, nodes=nodes, stage="extra", role="extra",
                                   value=value, part=part, noisy=noisy,
                                   tolerance=None, series=None))
    roles = {c.role for c in comps}
    for rec in records:
        if rec["role"] in KEY_ROLES and rec["role"] not in roles:
            raise ReadbackError(f"{path}: {rec['ref']} ({KEY_ROLES[rec['role']]}, role "
                                f"{rec['role']}) is missing: not the board of design.json")
    return Circuit(CHANNEL, ports, comps)


@dataclass(frozen=True)
class Difference:
    """One component of the netlist that differs from the design."""

    ref: str
    what: str          # 'value', 'nodes', 'part', 'extra', 'missing'
    generated: str
    found: str

    @property
    def text(self) -> str:
        return f"{self.ref} {self.what}: generated {self.generated}, found {self.found}"


def differences(circuit: Circuit, records: Sequence[Record]) -> list[Difference]:
    """The components of ``circuit`` that differ from design.json's records."""
    out: list[Difference] = []
    have = {c.ref: c for c in circuit.components}
    for rec in records:
        c = have.get(rec["ref"])
        if c is None:
            out.append(Difference(rec["ref"], "missing", rec["label"], "absent"))
            continue
        if rec["kind"] == "U":
            if str(c.part).lower() != rec["part"].lower():
                out.append(Difference(c.ref, "part", rec["part"], str(c.part)))
        elif abs(c.ohms_or_farads / rec["value_si"] - 1) > 1e-9:
            out.append(Difference(c.ref, "value", short(rec["value_si"]), short(c.ohms_or_farads)))
        if [n.lower() for n in c.nodes] != [n.lower() for n in rec["nodes"]]:
            out.append(Difference(c.ref, "nodes", " ".join(rec["nodes"]), " ".join(c.nodes)))
    known = {r["ref"] for r in records}
    for c in circuit.components:
        if c.ref not in known:
            val = c.part or (short(c.value) if c.value is not None else "")
            out.append(Difference(c.ref, "extra", "absent",
                                  f"{c.kind} {' '.join(c.nodes)} {val}".strip()))
    return out


@dataclass
class BuiltBoard:
    """A build folder read back: the design it was built for, the circuit
    its channel.cir holds, what that circuit realizes, how it differs from
    what build would write, and the digest of the files."""

    folder: Path
    record: dict[str, Any]
    design: Design
    circuit: Circuit
    realized: Realized
    differences: list[Difference]
    digest: str

    @property
    def alpha_requested(self) -> float:
        """The α the design asked for (its realized α is ``realized``'s)."""
        return self.realized["alpha"]["requested"]


def digest_of(folder: str | Path) -> str:
    """SHA-256 over design.json, channel.cir and models.lib of ``folder``."""
    h = hashlib.sha256()
    for name in (DESIGN_FILE, CHANNEL_FILE, MODELS_FILE):
        h.update(name.encode())
        h.update((Path(folder) / name).read_bytes())
    return h.hexdigest()


def read_build(folder: str | Path) -> BuiltBoard:
    """The BuiltBoard of a build folder; BuildFolderError (exit 2) when the
    folder or its files are missing or are not this board."""
    d = Path(folder)
    path = d / DESIGN_FILE
    if not d.is_dir():
        raise BuildFolderError(f"DIR = {d}: no such folder (run circuitgen build first)")
    if not path.exists():
        raise BuildFolderError(f"DIR = {d}: no design.json there (run circuitgen build --out {d})")
    text = read_text(path, BuildFolderError)
    try:
        rec = json.loads(text)
        design = design_from_dict(rec["inputs"], origin=str(path))
        alpha = rec["realized"]["alpha"]["requested"]
        design = validate(replace(design, alpha=alpha))
        records = rec["components"]
    except (ValueError, KeyError, TypeError) as exc:
        raise BuildFolderError(f"{path}: not a circuitgen design.json ({exc})") from None
    for name in (CHANNEL_FILE, MODELS_FILE):
        if not (d / name).exists():
            raise BuildFolderError(f"DIR = {d}: {name} missing")
    models = model_names(read_text(d / MODELS_FILE, ReadbackError))
    ckt = parse_channel(read_text(d / CHANNEL_FILE, ReadbackError), records, models,
                        path=str(d / CHANNEL_FILE))
    try:
        realized = realized_as_designed(design, ckt, alpha)
    except (KeyError, ValueError, ZeroDivisionError) as exc:
        raise ReadbackError(f"{d / CHANNEL_FILE}: cannot compute the realized figures "
                            f"({exc})") from None
    return BuiltBoard(d, rec, design, ckt, realized, differences(ckt, records), digest_of(d))


def design_circuit(records: Sequence[Record]) -> Circuit:
    """The circuit as build wrote it, from design.json's component records."""
    comps = [Component(ref=r["ref"], kind=r["kind"], nodes=tuple(r["nodes"]), stage=r["stage"],
                       role=r["role"], value=r.get("value_si"), part=r.get("part"),
                       series=r.get("series"), tolerance=r.get("tolerance"))
             for r in records]
    return Circuit(CHANNEL, PORTS, comps)
