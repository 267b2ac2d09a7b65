"""The one place circuitgen talks to ngspice: ``ngspice -b`` on a deck file
(:func:`run_batch`, every simulation of verify, the Monte Carlo and the
tests' plain-ngspice checks) and PySpice's shared-library mode (ngspice 39,
libngspice0) for the tests' own small decks (:class:`Ngspice`).

PySpice 1.5 does not know ngspice 39 by name (it logs "Unsupported Ngspice
version") and raises simulator failures as NameError; both are handled here.
"""

from __future__ import annotations

import ctypes.util
import logging
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from circuitgen.core.errors import SimulationError, SimulatorMissing

__all__ = ["FATAL", "INSTALL_HINT", "find_library", "find_executable", "Ngspice", "run_batch",
           "fatal_lines", "have_ngspice"]

INSTALL_HINT = ("install ngspice 39 and its shared library: "
                "sudo apt-get install ngspice libngspice0 (Debian/Ubuntu), "
                "or set NGSPICE_LIBRARY_PATH to libngspice.so")

FATAL = re.compile(r"^\s*(error\b|fatal)|timestep too small|singular matrix|"
                    r"aborted|no convergence|simulation interrupted", re.IGNORECASE)

_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/libngspice.so.0",
               "/usr/lib/aarch64-linux-gnu/libngspice.so.0",
               "/usr/lib/libngspice.so.0", "/usr/local/lib/libngspice.so.0",
               "/usr/lib64/libngspice.so.0", "/usr/local/lib/libngspice.so")


def find_library() -> str:
    """Path of libngspice, or SimulatorMissing."""
    env = os.environ.get("NGSPICE_LIBRARY_PATH")
    if env and Path(env).exists():
        return env
    for c in _CANDIDATES:
        if Path(c).exists():
            return c
    found = ctypes.util.find_library("ngspice")
    if found:
        for d in ("/usr/lib", "/usr/local/lib", "/usr/lib/x86_64-linux-gnu",
                  "/usr/lib/aarch64-linux-gnu"):
            if (Path(d) / found).exists():
                return str(Path(d) / found)
    raise SimulatorMissing(f"libngspice (the ngspice shared library) not found; {INSTALL_HINT}")


def find_executable() -> str:
    """Path of the ngspice program, or SimulatorMissing."""
    exe = shutil.which("ngspice")
    if not exe:
        raise SimulatorMissing(f"the ngspice program is not on PATH; {INSTALL_HINT}")
    return exe


def have_ngspice() -> bool:
    """Whether ngspice and its shared library are both installed."""
    try:
        find_library()
        find_executable()
        return True
    except SimulatorMissing:
        return False


class Ngspice:
    """One ngspice shared instance (a process holds one)."""

    _instance: Ngspice | None = None

    def __init__(self) -> None:
        os.environ["NGSPICE_LIBRARY_PATH"] = find_library()
        for name in ("PySpice", "PySpice.Spice.NgSpice.Shared"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        from PySpice.Spice.NgSpice.Shared import NgSpiceShared
        self._ng = NgSpiceShared.new_instance()

    @classmethod
    def get(cls) -> Ngspice:
        """The process's one instance (made on first use)."""
        if cls._instance is None:
            cls._instance = cls()
        return cls._instance

    def run(self, netlist: str) -> list[tuple[str, dict[str, Any]]]:
        """Load ``netlist`` (with its analysis lines) and run it.

        Returns the plots it made, in order: a list of (plot name, {vector
        name: numpy array}); complex vectors stay complex.
        """
        ng = self._ng
        failed = None
        try:
            ng.destroy()
            ng.load_circuit(netlist)
            before = set(ng.plot_names)
            try:
                ng.run()
            except Exception as exc:
                # PySpice 1.5 takes every stderr line that is not a
                # "Warning:" as an error, ngspice's "Note: ... gmin stepping"
                # included: judge by ngspice's own words and by the data.
                failed = exc
            log = list(ng.stdout.splitlines()) + list(ng.stderr.splitlines())
            names = [n for n in reversed(ng.plot_names) if n not in before and n != "const"]
            plots = []
            for name in names:
                plot = ng.plot(None, name)
                plots.append((name, {k: np.asarray(v._data) for k, v in plot.items()}))
        except Exception as exc:  # PySpice raises NameError and its own types
            raise SimulationError(f"ngspice failed on the netlist: {type(exc).__name__}: "
                                  f"{str(exc).strip()[:200]}") from None
        finally:
            try:
                ng.remove_circuit()
            except Exception:
                pass
        bad = fatal_lines(log)
        if bad or (failed is not None and not plots):
            why = bad[0] if bad else f"{type(failed).__name__}: {failed}"
            raise SimulationError(f"ngspice failed: {why}")
        if not plots:
            raise SimulationError("ngspice ran no analysis (check the netlist's analysis lines)")
        return plots


def fatal_lines(log: list[str]) -> list[str]:
    """The lines of an ngspice log that say it failed (:data:`FATAL`)."""
    return [ln.strip() for ln in log if FATAL.search(ln)]


def run_batch(path: str | Path, timeout: float = 600.0) -> tuple[int, str]:
    """Run ``ngspice -b path`` in the file's folder, as a user would.

    Returns (exit status, combined output); a SimulationError naming the
    file when it runs over ``timeout`` seconds."""
    exe = find_executable()
    p = Path(path)
    try:
        proc = subprocess.run([exe, "-b", p.name], cwd=p.parent, capture_output=True,
                              text=True, encoding="utf-8", errors="replace",
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        raise SimulationError(f"ngspice: {p} ran over {timeout:g} s") from None
    return proc.returncode, proc.stdout + proc.stderr
