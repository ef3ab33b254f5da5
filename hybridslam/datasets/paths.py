"""Where a relative dataset path points, for the loaders' error messages."""

from __future__ import annotations

import os

__all__ = ["resolved_note"]


def resolved_note(path: str | os.PathLike) -> str:
    """``" (a relative path: 'ABS' from the working directory 'CWD')"`` for a relative ``path``,
    ``""`` for an absolute one: a relative ``dataset.path`` resolves against the working
    directory, so a message that shows it as typed does not say where it looked."""
    path = os.fspath(path)
    if os.path.isabs(path):
        return ""
    return f" (a relative path: '{os.path.abspath(path)}' from the working directory " \
           f"'{os.getcwd()}')"
