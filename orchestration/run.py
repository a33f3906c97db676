"""Run the paper's comparison: `python orchestration/run.py` (see --help; orchestration/cli.py).

Sets up the pinned environment on first use (orchestration/bootstrap.py), builds the stale
FMUs and SSP archives, then runs the command.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

if __name__ == "__main__":
    from orchestration import interrupt
    interrupt.install()         # from here a signal is a stop request (orchestration/cli.py)
    from orchestration.bootstrap import ensure_environment
    try:
        with interrupt.raising():
            ensure_environment()
    except interrupt.Interrupted as stopped:
        print(f"error: {stopped}", file=sys.stderr)
        sys.exit(stopped.exit_code)
    from orchestration.cli import main
    sys.exit(interrupt.finish(main()))
