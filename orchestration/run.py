"""Run the paper's comparison: `python orchestration/run.py` (see --help; orchestration/cli.py).

Sets up the pinned environment on first use (orchestration/bootstrap.py), builds the stale
FMUs and SSP archives, then runs the command.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from orchestration.bootstrap import ensure_environment  # noqa: E402

ensure_environment()

from orchestration.cli import main  # noqa: E402

sys.exit(main())
