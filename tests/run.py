"""The project's test command: `python tests/run.py [pytest options]`.

Sets up the pinned environment on first use (orchestration/bootstrap.py), builds the FMUs
and SSP archives that are stale (conftest.py would too; here the build's progress shows),
then runs pytest on tests/.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

# Guarded: a test's worker processes (spawned, e.g. tests/test_native_closed_loop.py) import
# this file as their main module, and must not run the suite again.
if __name__ == "__main__":
    from orchestration.bootstrap import ensure_environment
    ensure_environment()
    import pytest
    from orchestration.build import build_all
    from orchestration.paths import PROJECT_ROOT
    build_all()
    sys.exit(pytest.main(["-p", "no:cacheprovider", str(PROJECT_ROOT / "tests"),
                          *sys.argv[1:]]))
