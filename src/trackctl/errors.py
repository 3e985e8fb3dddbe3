"""Errors for bad user input: one line that names the file, the key and what was expected."""

from __future__ import annotations


class FieldError(ValueError):
    """A config value that passed type validation but does not fit where it is used.

    Parameters
    ----------
    key : str
        The key, relative to the component's table (e.g. ``"kp"``).
    message : str
        What was expected.
    """

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


class ScenarioError(ValueError):
    """A scenario that cannot be run as written.

    Parameters
    ----------
    source : str
        The file (and any ``--set`` overrides) the scenario came from.
    key : str
        Dotted path of the offending key, e.g. ``"plant.no_such_key"``; empty for the file.
    message : str
        What was expected.
    """

    def __init__(self, source: str, key: str, message: str):
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {message}")
        self.source = source
        self.key = key
        self.message = message
