"""The orchestration: build, SSP master, runs, metrics, figures, reports, regression, sweeps,
benchmark (README, "Layout"). Importing it makes the model library (fmus/common: auvmslib,
auvmsfmi) importable, the one place that puts it on sys.path.

Its modules import only downward (tests/test_layers.py holds the layer of each): the ground
floor (paths, errors, atomic, bootstrap), the SSP package, the build, then the runs, metrics,
figures, reports, regression, sweeps and benchmark, and the command line (cli) on top,
imported by nothing but the entry script run.py.
"""
import sys

from orchestration.paths import LIBRARY_DIR

if str(LIBRARY_DIR) not in sys.path:
    sys.path.insert(0, str(LIBRARY_DIR))
