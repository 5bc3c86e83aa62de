"""The project's error types: what a user did wrong, said in one line.

Every error a user can cause (a bad file, a bad option, a dataset that breaks the layout) is a
:class:`NopeError`. The entry point (:func:`nope_pl.cli.main`) prints its message as one line
and exits with status 2; anything else is a bug and keeps its traceback under ``--debug`` (or
``NOPE_PL_DEBUG=1``). Each subclass is also a ``ValueError`` so that library callers who catch
``ValueError`` keep working. A :class:`NopeWarning` is printed as one ``warning: ...`` line.
"""

from __future__ import annotations

__all__ = ["CheckpointError", "NopeError", "NopeWarning"]


class NopeError(ValueError):
    """A problem with the user's input; the message names the file or option and the fix."""


class CheckpointError(NopeError):
    """A checkpoint file that cannot be read safely or is not of the expected kind."""


class NopeWarning(UserWarning):
    """An input that is accepted but probably not as meant; the CLI prints it as one line."""
