"""Vendor SPICE models in the design file (``[models]``, issue 21): one
entry per library part, read and checked here, turned into a wrapper
subcircuit by :func:`circuitgen.emit.models.models_text`.

    [models.AD8429]
    file = "vendor/AD8429.cir"          # relative to the design file
    subckt = "AD8429"                   # the vendor's subcircuit
    pins = ["inn", "rg2", "rg1", "inp", "vee", "ref", "out", "vcc"]
    ngbehavior = "ps"                   # optional: ngspice's compatibility mode

``pins`` lists the vendor subcircuit's terminals in its own order, each
named with circuitgen's terminal name for the part (:data:`TERMINALS`).
A refusal is one line naming the key, its value and what is accepted.

>>> TERMINALS["AD8429"]
('inp', 'inn', 'rg1', 'rg2', 'ref', 'out', 'vcc', 'vee')
>>> subckt_terminals(".SUBCKT OPA 1 2 3 4 5 PARAMS: G=1\\n.ENDS")
{'opa': ('1', '2', '3', '4', '5')}
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path

from circuitgen.core.errors import DesignFileError
from circuitgen.model.design import ModelFile
from circuitgen.model.parts import PARTS, DiodePair, InAmp, OpAmp, Reference

__all__ = ["TERMINALS", "NGBEHAVIORS", "subckt_terminals", "parse_models", "vendor_text",
           "ngbehavior_of", "spiceinit_text"]

_KIND_TERMINALS: dict[type, tuple[str, ...]] = {
    OpAmp: ("inp", "inn", "out", "vcc", "vee"),
    InAmp: ("inp", "inn", "rg1", "rg2", "ref", "out", "vcc", "vee"),
    Reference: ("vin", "out", "gnd", "nr"),
    DiodePair: ("a", "k", "ca"),
}

#: circuitgen's terminals of each library part, in its subcircuit's order
#: (the ports of models.lib's subcircuit, the nodes of channel.cir's instances)
TERMINALS: dict[str, tuple[str, ...]] = {
    name: next(t for k, t in _KIND_TERMINALS.items() if isinstance(p, k))
    for name, p in PARTS.items()}

#: ngspice 39's compatibility modes (``set ngbehavior=…``)
NGBEHAVIORS = ("all", "ps", "psa", "lt", "lta", "ltps", "ltpsa", "hs", "hsa", "spice3", "ki")

_KEYS = ("file", "subckt", "pins", "ngbehavior")
_RECORD_KEYS = ("path", "sha256")          # design.json's inputs.models only


def _logical(text: str) -> list[str]:
    """Lines with '+' continuations joined, comments ('*', ';') dropped."""
    out: list[str] = []
    for raw in text.splitlines():
        s = raw.split(";", 1)[0].strip()
        if not s or s.startswith("*"):
            continue
        if s.startswith("+") and out:
            out[-1] += " " + s[1:].strip()
        else:
            out.append(s)
    return out


def subckt_terminals(text: str) -> dict[str, tuple[str, ...]]:
    """{subcircuit name (lower case): its terminals} of a SPICE library
    text; a terminal list ends at ``PARAMS:`` or the first ``name=value``."""
    out: dict[str, tuple[str, ...]] = {}
    for ln in _logical(text):
        tok = ln.split()
        if tok[0].lower() != ".subckt" or len(tok) < 2:
            continue
        pins: list[str] = []
        for t in tok[2:]:
            if t.lower().startswith("params:") or "=" in t:
                break
            pins.append(t)
        out[tok[1].lower()] = tuple(pins)
    return out


def _read(path: Path) -> str:
    return path.read_bytes().decode("utf-8", errors="replace")


def _entry(part: str, val: object, base: Path, origin: str) -> ModelFile:
    key = f"models.{part}"
    if part not in PARTS:
        raise DesignFileError(f"{origin}: [{key}]: not a library part; parts: "
                              f"{', '.join(PARTS)}")
    if not isinstance(val, Mapping):
        raise DesignFileError(f"{origin}: [{key}] must be a table (file, subckt, pins)")
    record = "sha256" in val
    allowed = _KEYS + (_RECORD_KEYS if record else ())
    for k in val:
        if k not in allowed:
            raise DesignFileError(f"{origin}: unknown key {key}.{k}; accepted: "
                                  f"{', '.join(_KEYS)}")
    for k in ("file", "subckt", "pins"):
        if k not in val:
            raise DesignFileError(f"{origin}: [{key}]: missing key {k}; keys: {', '.join(_KEYS)}")
    for k in ("file", "subckt", "ngbehavior") + (_RECORD_KEYS if record else ()):
        if k in val and not (isinstance(val[k], str) and (val[k] or k == "ngbehavior")):
            raise DesignFileError(f"{origin}: {key}.{k} = {val[k]!r}: must be a non-empty string")
    ngb = str(val.get("ngbehavior", ""))
    if ngb and ngb not in NGBEHAVIORS:
        raise DesignFileError(f"{origin}: {key}.ngbehavior = {ngb!r}: must be one of "
                              f"{', '.join(NGBEHAVIORS)}")
    pins = val["pins"]
    if not isinstance(pins, (list, tuple)) or not all(isinstance(p, str) for p in pins):
        raise DesignFileError(f"{origin}: {key}.pins = {pins!r}: must be a list of terminal names")
    ours = TERMINALS[part]
    file, subckt = str(val["file"]), str(val["subckt"])
    if record:                   # design.json: what the build used, not read again
        return ModelFile(part, file, str(val["path"]), subckt, tuple(pins), ngb,
                         str(val["sha256"]))
    path = (base / file).resolve()
    if not path.is_file():
        raise DesignFileError(f"{origin}: {key}.file = {file!r}: no such file ({path})")
    defined = subckt_terminals(_read(path))
    if subckt.lower() not in defined:
        raise DesignFileError(f"{origin}: {key}.subckt = {subckt!r}: not defined in {file} "
                              f"(it defines {', '.join(sorted(defined)) or 'no subcircuit'})")
    theirs = defined[subckt.lower()]
    if len(pins) != len(theirs):
        raise DesignFileError(
            f"{origin}: {key}.pins has {len(pins)} names, {subckt} in {file} has {len(theirs)} "
            f"terminals ({' '.join(theirs)}): name each with one of {', '.join(ours)}")
    if sorted(p.lower() for p in pins) != sorted(ours):
        raise DesignFileError(
            f"{origin}: {key}.pins = {list(pins)}: must name each of {', '.join(ours)} once, "
            f"in the order of {subckt}'s terminals ({' '.join(theirs)})")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return ModelFile(part, file, str(path), subckt, tuple(p.lower() for p in pins), ngb, digest)


def parse_models(val: object, base: str | Path, origin: str) -> tuple[ModelFile, ...]:
    """The ``[models]`` table of a design file (files relative to ``base``)
    or design.json's ``inputs.models`` (entries with their ``sha256``: not
    read again); a DesignFileError (exit 2) naming the key otherwise."""
    if not isinstance(val, Mapping):
        raise DesignFileError(f"{origin}: [models] must be a table of [models.<part>] tables")
    out = tuple(_entry(str(part), v, Path(base), origin) for part, v in val.items())
    modes = sorted({m.ngbehavior for m in out if m.ngbehavior})
    if len(modes) > 1:
        raise DesignFileError(f"{origin}: models.*.ngbehavior = {', '.join(modes)}: one "
                              "ngspice compatibility mode for every deck; give the same")
    return out


def ngbehavior_of(models: tuple[ModelFile, ...]) -> str:
    """The ngspice compatibility mode the vendor models ask for ('' none)."""
    return next((m.ngbehavior for m in models if m.ngbehavior), "")


def spiceinit_text(models: tuple[ModelFile, ...]) -> str:
    """The ``.spiceinit`` a folder of decks needs for the vendor models'
    ngbehavior ('' when none asks for one): ngspice reads it from the
    folder it runs in, before it parses a deck."""
    ngb = ngbehavior_of(models)
    return (f"* written by circuitgen: the vendor models ask for it ([models])\n"
            f"set ngbehavior={ngb}\n" if ngb else "")


def vendor_text(m: ModelFile) -> str:
    """The vendor file's text, as it was when the design file was read; a
    DesignFileError when it is gone or has changed since."""
    path = Path(m.path)
    if not path.is_file():
        raise DesignFileError(f"models.{m.part}.file = {m.file!r}: no such file ({path})")
    data = path.read_bytes()
    if m.sha256 and hashlib.sha256(data).hexdigest() != m.sha256:
        raise DesignFileError(f"models.{m.part}.file = {m.file!r}: changed since the design "
                              f"file was read (sha256 {m.sha256[:12]}…)")
    return data.decode("utf-8", errors="replace")

