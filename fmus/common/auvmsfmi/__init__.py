"""FMI adapter support shared by the project's FMUs (bundled into each of them under a name
unique to its build, auvmsfmi_b<digest>: orchestration/build.py)."""
