"""The native FMUs in other hosts and builds:
- the project's C host (tests/native/fmi2_host.c) and the FMUs copied to a folder outside
  the checkout, started with an empty environment: every FMU and a closed loop give, bit for
  bit, what the pythonfmu FMUs give in FMPy;
- the win64 binaries in a win64 build of the C host under Debian's wine: within 1e-12 of the
  linux64 binaries (the C libraries' cos, sin, pow differ in the last bit);
- libcosim (libcosimpy) on a native SSP archive, against the project's master;
- each FMU compiled from its own sources/ by FMPy (CMake) runs and agrees bit for bit with
  the shipped binary."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.build import build_platform_binary

from auvmslib.interface import CONTROLLERS as REGISTRY, MODELS
from cosim_helpers import (BARE_ENVIRONMENT, CONTROLLER_STARTS, HOST_SOURCE, PLANT_STARTS,
                           CoSimulation, Instance, closed_loop, host_description, host_results,
                           merged, run_c_host, run_fmpy)
from native_systems import libcosim_values
from orchestration.native_build import (MINGW_INSTALL, WINDOWS_COMPILER, fmi2_headers,
                                        native_fmu_path)
from orchestration.paths import BUILD_DIR, ssp_path
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem

CONTROLLERS = tuple(c.model.name for c in REGISTRY.values())
WINE_INSTALL = "apt-get install wine wine64"
WINE_PREFIX = BUILD_DIR / "wine"  # created on the first run (about 20 s), then reused
WINE_TOLERANCE = 1e-12
LIBCOSIM_STOP_TIME = 20.0
LIBCOSIM_TOLERANCE = 1e-9


def unpack(model: str, folder: Path) -> Path:
    target = folder / model
    with zipfile.ZipFile(native_fmu_path(model)) as archive:
        archive.extractall(target)
    return target


@pytest.fixture(scope="module")
def outside(tmp_path_factory) -> Path:
    """A folder outside the checkout holding the unpacked native FMUs."""
    folder = tmp_path_factory.mktemp("outside")
    for model in MODELS:
        unpack(model, folder)
    return folder


def every_fmu(folder: Path, steps: int = 1000) -> CoSimulation:
    """Each native FMU alone (with driving start values) and the RSIFLC closed loop, side by
    side in one host process, every output recorded."""
    from fmpy import read_model_description
    singles = []
    for model in MODELS:
        starts = PLANT_STARTS if model == "AuvmsPlant" else \
            CONTROLLER_STARTS if model in CONTROLLERS else {}
        outputs = [v.name for v in read_model_description(str(folder / model)).modelVariables
                   if v.causality == "output"]
        singles.append(CoSimulation([Instance(model, model, dict(starts),
                                              unzipped=folder / model)],
                                    recorded=[(model, name) for name in outputs], steps=steps))
    loop = closed_loop("RsiflcController", prefix="loop_", steps=steps)
    for instance in loop.instances:
        instance.unzipped = folder / instance.model
    return merged(*singles, loop)


def max_difference(a, b) -> float:
    assert a.columns.keys() == b.columns.keys()
    return max(float(np.max(np.abs(a.columns[name] - b.columns[name]))) for name in a.columns)


# -- the C host, outside the checkout, empty environment ----------------------------------
def test_every_native_fmu_in_the_c_host_outside_the_checkout_equals_pythonfmu(c_host,
                                                                             outside):
    host = outside / "fmi2_host"
    shutil.copy2(c_host, host)
    simulation = every_fmu(outside)
    native = run_c_host(host, simulation, outside)
    for instance in simulation.instances:  # the same in FMPy with the pythonfmu FMUs
        instance.unzipped = None
    python = run_fmpy(simulation)
    assert max_difference(native, python) == 0.0
    assert np.ptp(native.columns["AuvmsPlant.psi"]) > 0.1  # the plant moved
    assert np.abs(native.columns["RsiflcController.fx_task"]).max() > 0.1  # it controlled
    tracking = np.hypot(native.columns["loop_plant.ee_x"] - native.columns["loop_trajectory.xd"],
                        native.columns["loop_plant.ee_y"] - native.columns["loop_trajectory.yd"])
    assert tracking.max() < 0.02


def test_a_refusal_in_the_c_host_is_an_error_with_its_message(c_host, outside, tmp_path):
    simulation = CoSimulation([Instance("fmu", "AuvmsPlant", {"m_v": -1.0},
                                        unzipped=outside / "AuvmsPlant")], steps=1)
    process = run_c_host(c_host, simulation, tmp_path, check=False)
    assert process.returncode == 1  # the host's own exit after fmi2Error
    assert "m_v = -1.0 refused: it must be a finite number > 0" in process.stderr


# -- win64 under wine -------------------------------------------------------------------
def _wine() -> str | None:
    return shutil.which("wine")


@pytest.fixture(scope="module")
def wine_host(tmp_path_factory) -> Path:
    if shutil.which(WINDOWS_COMPILER) is None:
        pytest.skip(f"needs mingw-w64: {MINGW_INSTALL}")
    if _wine() is None:
        pytest.skip(f"needs wine: {WINE_INSTALL}")
    host = tmp_path_factory.mktemp("wine-host") / "fmi2_host.exe"
    subprocess.run([WINDOWS_COMPILER, "-O2", "-std=gnu11", "-Wall", "-Wextra", "-Werror",
                    "-static-libgcc", f"-I{fmi2_headers()}", "-o", str(host),
                    str(HOST_SOURCE)], check=True, capture_output=True)
    yield host
    subprocess.run(["wineserver", "-k"], env=_wine_environment(), capture_output=True)


def _wine_environment() -> dict[str, str]:
    WINE_PREFIX.mkdir(parents=True, exist_ok=True)
    return {"PATH": "/usr/bin:/bin", "HOME": str(WINE_PREFIX), "WINEPREFIX": str(WINE_PREFIX),
            "WINEARCH": "win64", "WINEDEBUG": "-all"}


def windows_path(path: Path) -> str:
    """The path as a Windows program under wine sees it (drive Z: is /)."""
    return "Z:" + str(path)


def test_the_win64_binaries_under_wine_agree_with_linux64(wine_host, c_host, outside, tmp_path):
    simulation = every_fmu(outside)
    linux = run_c_host(c_host, simulation, outside)
    description, csv = tmp_path / "system.txt", tmp_path / "results.csv"
    text = host_description(simulation)
    for model in MODELS:
        text = text.replace(f" {outside / model} ", f" {windows_path(outside / model)} ")
    description.write_text(text)
    process = subprocess.run(["env", "-i", *(f"{k}={v}" for k, v in _wine_environment().items()),
                              "wine", str(wine_host), windows_path(description),
                              windows_path(csv)], capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr[-3000:]
    windows = host_results(csv, process.stdout)
    difference = max_difference(windows, linux)
    print(f"win64 (wine) vs linux64: max |difference| = {difference:.3g}")
    assert difference <= WINE_TOLERANCE


# -- libcosim on a native SSP ------------------------------------------------------------
@pytest.mark.parametrize("controller", ["rsiflc", "smc"])
def test_libcosim_runs_a_native_ssp_as_our_master(tmp_path, controller):
    folder = tmp_path / controller
    with zipfile.ZipFile(ssp_path(controller, "native")) as archive:
        archive.extractall(folder)
    theirs = libcosim_values(folder, "paper.ssd", round(LIBCOSIM_STOP_TIME / 0.01))
    with SspSystem(folder) as system:
        ours = simulate(system, parameter_set="paper", stop_time=LIBCOSIM_STOP_TIME,
                        progress=False)[-1]
    compared = [name for name in theirs if name.split(".")[1] in ("ee_x", "ee_y", "x", "y",
                                                                   "psi", "q1", "q2")]
    assert len(compared) == 7
    for name in compared:
        assert abs(ours[name] - theirs[name]) <= LIBCOSIM_TOLERANCE, (name, ours[name],
                                                                     theirs[name])


# -- compiled from sources/ by FMPy ------------------------------------------------------
def test_each_fmu_compiled_from_its_sources_by_fmpy_agrees_bit_for_bit(outside, tmp_path,
                                                                      monkeypatch):
    compiled = tmp_path / "compiled"
    for model in MODELS:
        shutil.rmtree(unpack(model, compiled) / "binaries")
        (tmp_path / f"cmake-{model}").mkdir()
    # CMake comes with FMPy (a pip dependency) into this environment's bin folder.
    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("CMAKE_BUILD_PARALLEL_LEVEL", "2")
    with ThreadPoolExecutor(max_workers=2) as pool:
        for future in [pool.submit(build_platform_binary, compiled / model,
                                   tmp_path / f"cmake-{model}") for model in MODELS]:
            future.result()
    for model in MODELS:
        assert (compiled / model / "binaries" / "linux64" / f"{model}.so").exists()
    shipped, rebuilt = run_fmpy(every_fmu(outside, steps=500)), \
        run_fmpy(every_fmu(compiled, steps=500))
    assert max_difference(rebuilt, shipped) == 0.0
