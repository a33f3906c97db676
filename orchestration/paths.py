"""Where the project's files are: one home for each folder the orchestration reads or writes.

Standard library only (orchestration/bootstrap.py uses it before any dependency exists).
"""
from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
# The model library and the FMI adapter support: these packages of fmus/common are bundled
# into every FMU.
LIBRARY_DIR = PROJECT_ROOT / "fmus" / "common"
LIBRARY_PACKAGES = ("auvmslib", "auvmsfmi")
BUILD_DIR = PROJECT_ROOT / "build"
FMU_DIR = BUILD_DIR / "fmus"
# The native (Python-free) FMUs, <ModelName>.fmu, when they are built.
NATIVE_FMU_DIR = FMU_DIR / "native"
NATIVE_DIR = BUILD_DIR / "native"
SSP_DIR = BUILD_DIR / "ssp"
PARAMETER_SET_DIR = PROJECT_ROOT / "ssp" / "parameter_sets"
RESULTS_DIR = PROJECT_ROOT / "results"
SWEEPS_DIR = RESULTS_DIR / "sweeps"
REFERENCE_DIR = PROJECT_ROOT / "regression"
PLANT_REFERENCE_CSV = PROJECT_ROOT / "fmus" / "plant" / "reference" / "AuvmsPlant_ref.csv"


def fmu_path(model_name: str) -> Path:
    """build/fmus/<model_name>.fmu."""
    return FMU_DIR / f"{model_name}.fmu"


def ssp_path(controller: str) -> Path:
    """build/ssp/auvms_<controller>.ssp, the system with that controller of the registry."""
    return SSP_DIR / f"auvms_{controller}.ssp"
