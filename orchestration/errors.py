"""The errors the orchestration's layers raise for the command line to print as one line
`error: ...` (exit code 2): each message names the problem and what to do."""


class UsageError(Exception):
    """A problem with what the user asked for."""


class ContractError(UsageError):
    """An FMU that does not meet its component's contract: one line per variable (`lines`),
    each printed as an `error:` line of its own."""

    def __init__(self, lines: list[str]):
        super().__init__("; ".join(lines))
        self.lines = list(lines)


class SspError(Exception):
    """A problem with an SSP file, the request or the run; the message is one line."""


class SspUnsupported(SspError):
    """The file uses an SSP 1.0 feature the master does not implement."""


class SspSimulationError(SspError):
    """An FMU call failed during the run."""


class SspBuildError(ValueError):
    """The FMUs or parameter sets do not fit the interface contract."""
