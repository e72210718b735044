"""User-facing errors: each names the file, field and expected value."""


class ReuseError(Exception):
    """An error caused by bad input; the CLI prints it on one line and exits 2."""


class ConfigError(ReuseError):
    pass


class CommandError(ReuseError):
    pass


class RunFileError(ReuseError):
    pass


class InputError(ReuseError):
    """An input that cannot be used as given: not a regular file, too large, too deep, too big a size."""


class OutputError(ReuseError):
    """An output that cannot be written: a folder in the way, no permission, disk full."""
