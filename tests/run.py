"""The project's test command: `python tests/run.py [pytest options]`.

Sets up the pinned environment on first use (orchestration/bootstrap.py), builds the FMUs
and SSP archives that are stale (conftest.py would too; here the build's progress shows),
then runs pytest on tests/.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from orchestration.bootstrap import ensure_environment  # noqa: E402

ensure_environment()

import pytest  # noqa: E402

from orchestration.build import build_all  # noqa: E402
from orchestration.paths import PROJECT_ROOT  # noqa: E402

build_all()
sys.exit(pytest.main(["-p", "no:cacheprovider", str(PROJECT_ROOT / "tests"), *sys.argv[1:]]))
