"""Unloading FMUs in any order while others live (issue 15, item 5): a C host
(tests/native/unload_host.c) that dlcloses each FMU's library after fmi2FreeInstance, in every
order of three FMUs, for both variants. The pythonfmu FMUs share one interpreter, which the
first of them to load pythonfmu's binary owns; its unloading must not end that interpreter
under the others (fmus/common/native/auvms_fmi2_shim.c keeps itself loaded)."""
from __future__ import annotations

import itertools
import subprocess
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from orchestration.bench import compile_c_host
from orchestration.paths import FMU_DIR, PROJECT_ROOT

HOST_SOURCE = Path(__file__).resolve().parent / "native" / "unload_host.c"
MODELS = ("AuvmsPlant", "TaskTrajectory", "RsiflcController")
VARIANTS = {"pythonfmu": FMU_DIR, "native": FMU_DIR / "native"}


@pytest.fixture(scope="module")
def unload_host(tmp_path_factory) -> Path:
    return compile_c_host(tmp_path_factory.mktemp("unload-host"), HOST_SOURCE)


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory):
    """variant -> the arguments of unload_host for MODELS (folder, identifier, GUID)."""
    found = {}
    for variant, folder in VARIANTS.items():
        fmus = [folder / f"{model}.fmu" for model in MODELS]
        if not all(fmu.exists() for fmu in fmus):
            continue
        arguments = []
        for fmu in fmus:
            directory = extract(str(fmu), str(tmp_path_factory.mktemp(f"{variant}-{fmu.stem}")))
            description = read_model_description(directory)
            arguments += [directory, description.coSimulation.modelIdentifier, description.guid]
        found[variant] = arguments
    return found


@pytest.mark.parametrize("order", list(itertools.permutations(range(len(MODELS)))),
                         ids=lambda order: "-".join(MODELS[i] for i in order))
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_unloading_in_any_order_while_others_live(unload_host, unpacked, variant, order):
    if variant not in unpacked:
        pytest.skip(f"the {variant} variant is not built ({VARIANTS[variant].relative_to(PROJECT_ROOT)}"
                    f"/{{{','.join(MODELS)}}}.fmu)")
    process = subprocess.run([str(unload_host), ",".join(map(str, order)), *unpacked[variant]],
                             capture_output=True, text=True, timeout=300,
                             env={"PATH": "/usr/bin:/bin"})
    assert process.returncode == 0, f"exit {process.returncode}: {process.stderr[-3000:]}"
    lines = process.stdout.split()
    assert process.stdout.splitlines()[-1] == "done"
    assert [line for line in process.stdout.splitlines()[len(MODELS):2 * len(MODELS)]] == \
        [f"unloaded {MODELS[i]}" for i in order]
    assert lines.count("started") == 2 * len(MODELS)
