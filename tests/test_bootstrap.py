"""Which interpreter the project's environment is built on (orchestration/bootstrap.py)."""
import sys

import pytest

from orchestration import bootstrap
from orchestration.bootstrap import choose_base_interpreter, interpreter_facts

SHARED = {"version": [3, 11], "static": False, "libpython": True, "venv": True}
STATIC = {"version": [3, 11], "static": True, "libpython": True, "venv": True}


def test_a_static_interpreter_builds_the_environment_itself():
    assert choose_base_interpreter("/cur", STATIC, {"/usr/bin/python3.11": STATIC}) == "/cur"


def test_a_shared_build_gives_way_to_a_static_one_of_the_same_version():
    candidates = {"/a": dict(STATIC, version=[3, 12]),      # another version
                  "/b": dict(STATIC, libpython=False),      # no shared library for C hosts
                  "/c": dict(STATIC, venv=False),           # cannot create a venv with pip
                  "/d": None,                               # does not run
                  "/e": SHARED,                             # shared like the current one
                  "/f": STATIC, "/g": STATIC}
    assert choose_base_interpreter("/cur", SHARED, candidates) == "/f"


def test_without_a_suitable_candidate_the_current_interpreter_stays():
    assert choose_base_interpreter("/cur", SHARED, {"/b": dict(STATIC, libpython=False)}) \
        == "/cur"
    assert choose_base_interpreter("/cur", None, {"/f": STATIC}) == "/cur"


def test_the_probe_reports_the_running_interpreter():
    facts = interpreter_facts(sys.executable)
    with open("/proc/self/maps") as maps:
        static = "libpython" not in maps.read()
    assert facts == {"version": list(sys.version_info[:2]), "static": static,
                     "libpython": facts["libpython"], "venv": facts["venv"]}
    assert facts["libpython"]  # the FMUs' C-host tests need it, so it exists here


def test_the_probe_of_a_missing_interpreter_is_none(tmp_path):
    assert interpreter_facts(str(tmp_path / "python3.11")) is None


def test_auvms_python_chooses_the_interpreter(monkeypatch):
    monkeypatch.setenv("AUVMS_PYTHON", sys.executable)
    assert bootstrap._base_interpreter() == sys.executable


def test_an_auvms_python_that_does_not_run_is_one_error_line(monkeypatch, tmp_path):
    monkeypatch.setenv("AUVMS_PYTHON", str(tmp_path / "python3.11"))
    with pytest.raises(SystemExit) as stop:
        bootstrap._base_interpreter()
    assert str(stop.value) == (f"error: AUVMS_PYTHON={tmp_path / 'python3.11'} does not run as "
                               "a Python interpreter; set it to a python3.X executable, or "
                               "unset it")
