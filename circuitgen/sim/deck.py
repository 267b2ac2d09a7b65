"""A testbench deck: the circuit lines, the analyses, the vectors it keeps.

A deck is plain ngspice: ``ngspice -b NAME.cir`` in its folder runs its
analyses (commands of its ``.control`` block) and writes each plot as a raw
file ``NAME.<plot>.raw`` (binary, every saved vector; ``.noise`` gives two plots, the spectrum and the
integrated totals). Files are included by a path relative to the deck's
folder, in quotes (a folder with a space is one path). ``text()`` without a
folder gives the circuit and its analyses alone, with absolute includes, for
the shared ngspice.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Deck", "include_path"]


def include_path(path: str | Path) -> str:
    """``path`` as the argument of an ngspice ``.include`` line: in double
    quotes, so that a folder with a space or a non-ASCII character is one
    path (ngspice 39 splits an unquoted path at the first space and takes
    a quoted one whole, relative to the deck's own folder when relative).

    >>> include_path(Path("../with space/channel.cir"))
    '"../with space/channel.cir"'
    """
    text = Path(path).as_posix()
    if '"' in text:                  # ngspice has no escape inside quotes
        return f"'{text}'"
    return f'"{text}"'


def _plot_kind(analysis: str) -> str:
    """ngspice's plot-name stem of an analysis line ('.ac ...' → 'ac')."""
    return analysis.split()[0].lstrip(".").lower()


@dataclass
class Deck:
    """``name``: file stem (``loop_closed``); ``includes``: files by path;
    ``lines``: the circuit; ``analyses``: dot lines; ``saves``: the
    vectors kept (``.save``; empty: all)."""

    name: str
    title: str
    includes: list[Path]
    lines: list[str]
    analyses: list[str]
    saves: list[str] = field(default_factory=list)
    #: .control commands before the analyses (e.g. ``optran …``)
    setup: list[str] = field(default_factory=list)
    #: the bench this deck is one case of (``fault_open`` for ``fault_open_g1``):
    #: each case in a deck of its own, one Newton system each (with several
    #: channels in one deck every channel takes the time steps and Newton
    #: iterations the hardest one needs: a vendor-style model's protection
    #: step took 248 s in one deck, 7.3 + 7.9 s in two); "" for a deck that
    #: is its own bench
    group: str = ""

    @property
    def bench(self) -> str:
        """The bench this deck belongs to: its group, or its own name."""
        return self.group or self.name

    def text(self, base: str | Path | None = None) -> str:
        """The deck for the shared ngspice (``base`` None: absolute includes)
        or, with ``base`` the folder it is written to, for ``ngspice -b``."""
        inc = [Path(p).resolve() for p in self.includes]
        if base is not None:
            inc = [Path(os.path.relpath(p, Path(base).resolve())) for p in inc]
        out = [f"* circuitgen deck {self.name}: {self.title}"]
        out += [f".include {include_path(p)}" for p in inc]
        out += list(self.lines)
        if self.saves:
            out.append(".save " + " ".join(self.saves))
        if base is None:
            out += list(self.analyses)
        else:
            out += self._control()
        out += [".end", ""]
        return "\n".join(out)

    def _analysis_plots(self) -> list[tuple[str, list[str]]]:
        """[(analysis, [ngspice's names of the plots it makes])], in order
        (``.noise`` makes two: the spectrum, then the totals)."""
        out: list[tuple[str, list[str]]] = []
        count: dict[str, int] = {}
        for an in self.analyses:
            kind, names = _plot_kind(an), []
            for _ in range(2 if kind == "noise" else 1):
                count[kind] = count.get(kind, 0) + 1
                names.append(f"{kind}{count[kind]}")
            out.append((an, names))
        return out

    def plots(self) -> list[str]:
        """ngspice's names of the plots the analyses make, in order."""
        return [p for _, names in self._analysis_plots() for p in names]

    def raw_files(self) -> list[str]:
        """The raw files the deck writes, one a plot."""
        return [f"{self.name}.{p}.raw" for p in self.plots()]

    def _control(self) -> list[str]:
        """``setup``, then each analysis as a command with its plots written
        after it. (Run by ``run`` from dot lines instead, each analysis
        repeated its own operating-point search; a closed loop with one
        averaging resistor ×10 took 57 s of them.)"""
        out = [".control", "set filetype=binary", *self.setup]
        for an, names in self._analysis_plots():
            out.append(an.lstrip("."))
            for plot in names:
                out += [f"setplot {plot}", f"write {self.name}.{plot}.raw"]
        out += ["quit", ".endc"]
        return out
