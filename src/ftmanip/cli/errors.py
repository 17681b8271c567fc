"""The one error the CLI reports: a message printed as one line, and the exit code."""


class CliError(Exception):
    """An error reported as one line (exit code ``code``, default 1)."""

    def __init__(self, message: str, code: int = 1):
        super().__init__(message)
        self.code = code
