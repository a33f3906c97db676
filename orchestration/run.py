"""Run the paper's comparison: `python orchestration/run.py` (see --help; orchestration/cli.py).

Sets up the pinned environment on first use (orchestration/bootstrap.py), builds the stale
FMUs and SSP archives, then runs the command.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

# Guarded: worker processes (spawned, see runs.py) import this file as their main module.
if __name__ == "__main__":
    from orchestration.bootstrap import ensure_environment
    ensure_environment()
    from orchestration.cli import main
    sys.exit(main())
