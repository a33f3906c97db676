"""FMI adapter support shared by the project's FMUs (bundled unchanged into each of them)."""
