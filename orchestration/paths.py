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


def shown(path: str | Path) -> str:
    """`path` as a message shows it: relative to the project (as the commands run from it)
    if it is inside, else as given."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(PROJECT_ROOT)) if resolved.is_relative_to(PROJECT_ROOT) \
        else str(path)


def fmu_path(model_name: str) -> Path:
    """build/fmus/<model_name>.fmu."""
    return FMU_DIR / f"{model_name}.fmu"


def system_name(controller: str, variant: str | None = None) -> str:
    """auvms_<controller>, or auvms_<controller>_<variant> for a variant of the FMUs (such as
    'native'): the name of the system with that controller of the registry and of its archive."""
    return f"auvms_{controller}" + (f"_{variant}" if variant else "")


def ssp_path(controller: str, variant: str | None = None) -> Path:
    """build/ssp/<system_name>.ssp, the system with that controller of the registry (on the
    pythonfmu FMUs, or on the FMUs of `variant`)."""
    return SSP_DIR / f"{system_name(controller, variant)}.ssp"
