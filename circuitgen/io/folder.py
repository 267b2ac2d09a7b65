"""The build folder: every file circuitgen writes into it, registered here
with what it is, and the one writer that puts files into it.

A file is either a *product* of the build (the netlists, design.json, the
BOM, the schematics) or *derived* from them by a later command (verify,
report, montecarlo). A build writes the products of the new design and
removes every other registered file of the folder in the same
all-or-nothing step (:func:`stale`), so a folder never shows the results
of another design; :func:`write_build` refuses a file that is not
registered, so no writer can add one a rebuild would forget.

>>> entry_of("schematic_filter.svg").writer, entry_of("report/noise.png").derived
('build', True)
>>> entry_of("notes.txt") is None
True
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from circuitgen.core.atomic import write_atomic

__all__ = ["OutputFile", "REGISTRY", "register", "entry_of", "stale", "write_build",
           "BOARD_FILE", "CHANNEL_FILE", "MODELS_FILE", "BENCH_FILE", "DESIGN_FILE", "BOM_FILE",
           "SCHEMATIC_FILE", "SCHEMATIC_STAGE_FILES", "schematic_file", "KICAD_DIR", "VERIFY_FILE",
           "RESULTS_FILE", "REPORT_FILE", "REPORT_DIR", "MONTECARLO_FILE", "MONTECARLO_CSV",
           "SPICEINIT_FILE"]


@dataclass(frozen=True)
class OutputFile:
    """One registered entry of a build folder: a file name, a glob pattern
    (``schematic_*.svg``) or a folder (``report/``, every file in it)."""

    name: str
    what: str
    writer: str
    derived: bool

    def matches(self, name: str) -> bool:
        """Whether the file ``name`` (relative to the folder) is this entry's."""
        if self.name.endswith("/"):
            return name.startswith(self.name)
        return fnmatch.fnmatchcase(name, self.name)

    @property
    def top(self) -> str:
        """The entry as it sits at the top of the folder (a folder without
        its slash)."""
        return self.name.rstrip("/")


#: Every entry of a build folder, by name.
REGISTRY: dict[str, OutputFile] = {}


def register(name: str, what: str, writer: str, derived: bool = False) -> str:
    """Add an entry to the registry; returns its name (a module's constant)."""
    if name in REGISTRY:
        raise ValueError(f"{name} is registered twice")
    REGISTRY[name] = OutputFile(name, what, writer, derived)
    return name


BOARD_FILE = register("board.cir", "both channels, supplies and sensors at rest", "build")
CHANNEL_FILE = register("channel.cir", "the circuitgen_channel subcircuit", "build")
MODELS_FILE = register("models.lib", "the macro-models", "build")
BENCH_FILE = register("bench.cir", "an AC check for plain ngspice", "build")
SPICEINIT_FILE = register(".spiceinit", "ngspice's start-up file: the vendor models' "
                          "ngbehavior (only with [models] asking for one)", "build")
DESIGN_FILE = register("design.json", "inputs, realized values, budgets, components", "build")
BOM_FILE = register("bom.csv", "bill of materials of the two-channel board", "build")
SCHEMATIC_FILE = register("schematic.svg", "the channel's schematic", "build")
SCHEMATIC_STAGE_FILES = register("schematic_*.svg", "one stage's schematic", "build")
KICAD_DIR = register("kicad/", "the board's KiCad 6 project (docs/kicad.md)", "build").rstrip("/")
VERIFY_FILE = register("verify.json", "every verification check and figure", "verify", True)
RESULTS_FILE = register("results.npz", "the simulation results verify checked", "verify", True)
REPORT_FILE = register("report.html", "the design report", "report", True)
REPORT_DIR = register("report/", "the report's plots as PNG", "report", True).rstrip("/")
MONTECARLO_FILE = register("montecarlo.json", "the Monte Carlo runs and yield", "montecarlo", True)
MONTECARLO_CSV = register("montecarlo.csv", "one row per Monte Carlo run", "montecarlo", True)


def schematic_file(stage: str | None = None) -> str:
    """The schematic file of the whole channel (``stage`` None) or of one
    stage: ``schematic_file("filter")`` is ``schematic_filter.svg``."""
    return SCHEMATIC_FILE if stage is None else SCHEMATIC_STAGE_FILES.replace("*", stage)


def entry_of(name: str) -> OutputFile | None:
    """The registered entry a file of a build folder belongs to, or None."""
    exact = REGISTRY.get(name)
    if exact is not None:
        return exact
    return next((e for e in REGISTRY.values() if e.matches(name)), None)


def stale(folder: str | Path, keep: Iterable[str]) -> list[str]:
    """The registered entries present in ``folder`` that are not among the
    files ``keep``: what a build of a new design removes. Top-level names,
    but for a folder entry some of whose files are kept (``kicad/``): its
    other files, by their names in ``folder`` (``kicad/old.kicad_sch``)."""
    out = Path(folder)
    if not out.is_dir():
        return []
    kept = set(keep)
    kept_tops = {n.split("/", 1)[0] for n in kept if "/" in n}
    found = []
    for p in sorted(out.iterdir()):
        name = p.name + ("/" if p.is_dir() else "")
        entry = entry_of(name)
        if entry is None or p.name in kept:
            continue
        if p.is_dir() and p.name in kept_tops:
            found += [n for n in (f.relative_to(out).as_posix() for f in sorted(p.rglob("*"))
                                  if not f.is_dir()) if n not in kept]
            continue
        found.append(p.name)
    return found


def write_build(folder: str | Path, files: Mapping[str, str | bytes],
                remove: Iterable[str] = ()) -> Path:
    """Write ``files`` (name → text or bytes) into the build folder
    ``folder`` and remove the entries ``remove``, all or nothing
    (:func:`circuitgen.core.atomic.write_atomic`). A name that is not a
    registered entry is a ValueError: register it here first."""
    unknown = [n for n in files if entry_of(n) is None]
    if unknown:
        raise ValueError(f"not a registered file of a build folder: {', '.join(unknown)} "
                         "(circuitgen.io.folder.register it)")
    # a later command's files (verify, report, montecarlo) go into DIR, a build's into --out
    param = "DIR" if all(entry_of(n).derived for n in files) else "--out"  # type: ignore[union-attr]
    return write_atomic(folder, files, remove=tuple(remove), param=param)
