"""Model library of the AUVMS co-simulation components: plain Python and numpy, no FMI.

Bundled unchanged into every FMU of the project (the package name is unique to the project,
since all pythonfmu FMUs of one process share one module cache).
"""
