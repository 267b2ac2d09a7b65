"""circuitgen report: the self-contained HTML design report of a build folder
(:func:`report`; docs/report.md).

* :mod:`~circuitgen.report.page`: reads the folder, assembles the page, writes it;
* :mod:`~circuitgen.report.plots`: the matplotlib figures and their PNGs;
* :mod:`~circuitgen.report.html`: HTML helpers, CSS and the tables;
* :mod:`~circuitgen.report.montecarlo_yield`: the Monte Carlo section.
"""

from __future__ import annotations

from circuitgen.io.folder import REPORT_DIR, REPORT_FILE
from circuitgen.report.html import comparison_rows, fmt
from circuitgen.report.montecarlo_yield import montecarlo_section
from circuitgen.report.page import report
from circuitgen.report.plots import FIGURES, OPTIONAL_FIGURES

__all__ = ["report", "FIGURES", "OPTIONAL_FIGURES", "comparison_rows", "fmt", "montecarlo_section",
           "REPORT_FILE", "REPORT_DIR"]
