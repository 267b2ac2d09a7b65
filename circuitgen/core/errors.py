"""One family of errors. Each subclass also derives from the builtin that a
caller would expect, so ``except ValueError`` catches a bad parameter."""

__all__ = ["CircuitgenError", "ParameterError", "DesignFileError", "BuildFolderError",
           "SimulatorMissing", "SimulationError", "ReportIncomplete"]


class CircuitgenError(Exception):
    """Base of every error circuitgen raises on purpose."""


class ParameterError(CircuitgenError, ValueError):
    """A design parameter is out of its accepted range.

    The message names the parameter, its value and what is accepted.
    """

    def __init__(self, name, value, accepted):
        self.name, self.value, self.accepted = name, value, accepted
        super().__init__(f"{name} = {value}: {accepted}")


class DesignFileError(CircuitgenError, ValueError):
    """The TOML design file cannot be read or is malformed or incomplete."""


class BuildFolderError(CircuitgenError, ValueError):
    """A build folder has no design, or its netlists do not match it."""


class SimulatorMissing(CircuitgenError, RuntimeError):
    """ngspice or its shared library is not installed."""


class SimulationError(CircuitgenError, RuntimeError):
    """ngspice failed on a netlist or did not converge."""


class ReportIncomplete(CircuitgenError, RuntimeError):
    """report.html was written, but with sections that failed (shown in red).

    ``path`` is the report, ``failed`` maps each failed section's id to why.
    """

    def __init__(self, path, failed):
        self.path, self.failed = path, dict(failed)
        super().__init__(f"{path} written with failed sections: " +
                         "; ".join(f"{k} ({v})" for k, v in self.failed.items()))
