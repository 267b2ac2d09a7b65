"""The suite's rule for ngspice (pyproject.toml): a test that needs it is
marked ``ngspice``; it skips where ngspice is missing, except under CI=true,
where it fails. Checked by running pytest, with this suite's conftest.py, on
three small tests in a process that cannot find the ngspice program."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

TESTS = Path(__file__).resolve().parent

CASES = '''import pytest


@pytest.mark.ngspice
def test_marked():
    pass


def test_takes_the_fixture(ngspice):
    pass


def test_plain():
    pass
'''


def _outcomes(tmp_path, ci, *args):
    """{test name: passed / skipped / failed} of a pytest run without ngspice."""
    (tmp_path / "conftest.py").write_text(       # this suite's conftest.py, hooks and all
        "import importlib.util\n"
        f"spec = importlib.util.spec_from_file_location('suite_conftest', {str(TESTS / 'conftest.py')!r})\n"
        "mod = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(mod)\n"
        "globals().update({k: v for k, v in vars(mod).items() if not k.startswith('__')})\n")
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    ngspice: needs ngspice\n")
    (tmp_path / "test_cases.py").write_text(CASES)
    xml = tmp_path / f"ci-{ci or 'unset'}.xml"
    # no ngspice on PATH: have_ngspice() is False, whatever the machine has
    env = dict(os.environ, PATH="/nonexistent", CI=ci)
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                    f"--junitxml={xml}", *args, "test_cases.py"],
                   cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    out = {}
    for case in ET.parse(xml).getroot().iter("testcase"):
        kinds = {child.tag for child in case} & {"skipped", "failure", "error"}
        out[case.get("name")] = ("failed" if kinds & {"failure", "error"}
                                 else "skipped" if kinds else "passed")
    return out


def test_needs_ngspice_skips_without_it(tmp_path):
    assert _outcomes(tmp_path, "") == {"test_marked": "skipped",
                                       "test_takes_the_fixture": "skipped",
                                       "test_plain": "passed"}


def test_needs_ngspice_fails_without_it_in_ci(tmp_path):
    assert _outcomes(tmp_path, "true") == {"test_marked": "failed",
                                           "test_takes_the_fixture": "failed",
                                           "test_plain": "passed"}


def test_not_ngspice_leaves_out_every_test_that_needs_it(tmp_path):
    assert _outcomes(tmp_path, "", "-m", "not ngspice") == {"test_plain": "passed"}

