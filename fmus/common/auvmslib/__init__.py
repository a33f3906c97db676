"""Model library of the AUVMS co-simulation components: plain Python, no FMI. numpy is
imported only by the conveniences that return arrays (analysis, tests): the FMUs run
without it.

Bundled into every FMU of the project under a name unique to that build (auvmslib_b<digest>,
orchestration/build.py), since all pythonfmu FMUs of one process share one module cache.
"""
