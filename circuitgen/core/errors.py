"""One family of errors, and the exit status of each.

Every error circuitgen raises on purpose is a :class:`CircuitgenError`. Each
subclass also derives from the builtin a caller would expect (``except
ValueError`` catches a bad parameter) and carries the command line's exit
status for it in ``exit_status``: the table :class:`ExitStatus` is the only
place a status is decided.

>>> err = ParameterError("fc", "0 Hz", "must be > 0 Hz")
>>> str(err), err.exit_status, isinstance(err, ValueError)
('fc = 0 Hz: must be > 0 Hz', <ExitStatus.BAD_INPUT: 2>, True)
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import IntEnum
from pathlib import Path

__all__ = ["ExitStatus", "CircuitgenError", "ParameterError", "DesignFileError",
           "BuildFolderError", "ReadbackError", "CatalogError", "IdentifyError",
           "SimulatorMissing", "SimulationError", "ReportIncomplete", "KicadLibraryMissing"]


class ExitStatus(IntEnum):
    """The exit statuses of the command line."""

    OK = 0
    CHECK_FAILED = 1        # a verify check (or --min-yield) failed
    BAD_INPUT = 2           # a parameter, design file, build folder or data file refused
    SIMULATOR = 3           # ngspice (or KiCad's libraries) missing or failing
    REPORT_INCOMPLETE = 4   # report.html written with a failed section
    INTERRUPTED = 130       # SIGINT (128 + 2, the shell's convention)


class CircuitgenError(Exception):
    """Base of every error circuitgen raises on purpose."""

    exit_status: ExitStatus = ExitStatus.SIMULATOR


class ParameterError(CircuitgenError, ValueError):
    """A design parameter is out of its accepted range.

    The message names the parameter, its value and what is accepted.
    """

    exit_status = ExitStatus.BAD_INPUT

    def __init__(self, name: str, value: object, accepted: str) -> None:
        self.name, self.value, self.accepted = name, value, accepted
        super().__init__(f"{name} = {value}: {accepted}")


class DesignFileError(CircuitgenError, ValueError):
    """The TOML design file cannot be read or is malformed or incomplete."""

    exit_status = ExitStatus.BAD_INPUT


class BuildFolderError(CircuitgenError, ValueError):
    """A build folder has no design, or its netlists do not match it."""

    exit_status = ExitStatus.BAD_INPUT


class ReadbackError(BuildFolderError):
    """channel.cir or models.lib cannot be read as this board."""


class CatalogError(CircuitgenError, LookupError):
    """A component with no orderable family (or an active part with no MPN)."""

    exit_status = ExitStatus.BAD_INPUT


class IdentifyError(CircuitgenError, ValueError):
    """A measured FRF cannot be read or fitted; the message says why, in one line."""

    exit_status = ExitStatus.BAD_INPUT


class SimulatorMissing(CircuitgenError, RuntimeError):
    """ngspice or its shared library is not installed."""

    exit_status = ExitStatus.SIMULATOR


class KicadLibraryMissing(CircuitgenError, FileNotFoundError):
    """KiCad 6's symbol libraries (or a symbol in them) are not installed."""

    exit_status = ExitStatus.SIMULATOR


class SimulationError(CircuitgenError, RuntimeError):
    """ngspice failed on a netlist or did not converge."""

    exit_status = ExitStatus.SIMULATOR


class ReportIncomplete(CircuitgenError, RuntimeError):
    """report.html was written, but with sections that failed (shown in red).

    ``path`` is the report, ``failed`` maps each failed section's id to why.
    """

    exit_status = ExitStatus.REPORT_INCOMPLETE

    def __init__(self, path: Path, failed: Mapping[str, str]) -> None:
        self.path, self.failed = path, dict(failed)
        super().__init__(f"{path} written with failed sections: " +
                         "; ".join(f"{k} ({v})" for k, v in self.failed.items()))
