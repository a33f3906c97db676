"""ModelStructure of every FMU, both variants: the outputs declare no direct feedthrough
(`dependencies=""`; their initial values depend on the parameters only), and the FMUs behave
so: setting inputs between steps leaves every output as it was until the next fmi2DoStep."""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

from auvmslib.interface import MODELS, fmu_variables
from fmu_helpers import RecordedFmu
from orchestration.native_build import native_fmu_path
from orchestration.paths import fmu_path

VARIANTS = {"pythonfmu": fmu_path, "native": native_fmu_path}
CASES = [pytest.param(variant, model, id=f"{variant}-{model}")
         for variant in VARIANTS for model in sorted(MODELS)]


def built(variant: str, model: str) -> Path:
    path = VARIANTS[variant](model)
    if not path.exists():
        pytest.skip(f"{path} is not built")
    return path


@pytest.mark.parametrize("variant, model", CASES)
def test_outputs_declare_no_direct_feedthrough(variant, model):
    with zipfile.ZipFile(built(variant, model)) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    variables = list(root.find("ModelVariables"))
    outputs = [str(i) for i, v in enumerate(variables, start=1) if v.get("causality") == "output"]
    declared = root.findall("ModelStructure/Outputs/Unknown")
    assert [u.get("index") for u in declared] == outputs
    assert {u.get("dependencies") for u in declared} == {""}
    # Initial values depend on the parameters (all of them, as declared), on no input.
    parameters = " ".join(str(i) for i, v in enumerate(variables, start=1)
                          if v.get("causality") == "parameter")
    initial = root.findall("ModelStructure/InitialUnknowns/Unknown")
    assert [u.get("index") for u in initial] == outputs
    assert {u.get("dependencies") for u in initial} == {parameters}


@pytest.mark.parametrize("variant, model", CASES)
def test_setting_inputs_changes_no_output_before_the_next_step(variant, model):
    specs = fmu_variables(model)
    inputs = [s.name for s in specs if s.causality == "input"]
    outputs = [s.name for s in specs if s.causality == "output"]
    if not inputs:
        pytest.skip(f"{model} has no inputs")
    with RecordedFmu(built(variant, model), f"structure-{variant}-{model}") as fmu:
        fmu.initialize()
        fmu.fmu.doStep(0.0, 0.01)
        before = fmu.get(*outputs)
        fmu.set(**{name: 0.5 + 0.1 * i for i, name in enumerate(inputs)})
        assert fmu.get(*outputs) == before
        fmu.fmu.doStep(0.01, 0.01)
        assert fmu.get(*outputs) != before
