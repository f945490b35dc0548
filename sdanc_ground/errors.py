"""One exception family. Messages name the file, key or frame a person has to look at."""


class SdancError(Exception):
    """Base of every error the toolkit raises on purpose. The CLI prints it as one line."""

    exit_code = 1


class UsageError(SdancError):
    """A command line, scenario or parameter file that cannot be used as written (exit code 2)."""

    exit_code = 2


class ScenarioError(UsageError):
    """A scenario key that is unknown, mistyped or out of its range."""


class InputUnreadableError(SdancError):
    """An input recording from which nothing could be decoded (exit code 3)."""

    exit_code = 3
