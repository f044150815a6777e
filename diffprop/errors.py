"""Errors that reach the user as one line (the CLI prints them without a traceback)."""


class DiffpropError(Exception):
    """Base class: its message is printed as ``diffprop: error: <message>``."""


class CaseError(DiffpropError, ValueError):
    """Bad input in a case file or table: the message names the file, the key and the range."""


class ConvergenceError(DiffpropError, RuntimeError):
    """An iteration that the user asked to be strict about did not converge."""
