"""SSP 1.0 systems: the format (format.py), reading and checking a system (reader.py),
running it (master.py), its results as CSV (results.py), and the project's archives
(builder.py)."""
