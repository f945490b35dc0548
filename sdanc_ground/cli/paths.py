"""Checks of the command line's paths before any work starts, and the boundary that turns the
reading of an input into the toolkit's errors.

An input that cannot be read is exit code 3 (``InputUnreadableError``); an output path that is a
file, lies under a file or cannot be written is exit code 2 (``UsageError``). Every message names
the path. Nothing here opens an input: opening a FIFO with no writer would block forever.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputUnreadableError, UsageError


def check_input(path: Path) -> None:
    """Refuse an input that does not exist, is a directory or may not be read (exit code 3)."""
    try:
        os.stat(path)
    except OSError as exc:
        raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if os.path.isdir(path):
        raise InputUnreadableError(f"{path}: cannot read: is a directory")
    if not os.access(path, os.R_OK):
        raise InputUnreadableError(f"{path}: cannot read: permission denied")


def check_output_dir(path: Path, option: str) -> None:
    """Refuse an output directory that is a file, under a file or not writable (exit code 2)."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path}: exists and is not a directory")
    _check_creatable(path, option)


def check_output_file(path: Path, option: str) -> None:
    """Refuse an output file that is a directory, under a file or not writable (exit code 2)."""
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a directory, expected a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError(f"{option} {path}: not writable")
    _check_creatable(path.parent, option, of=path)


def _check_creatable(directory: Path, option: str, of: Path | None = None) -> None:
    """``directory`` exists as a writable directory or can be made under its nearest ancestor."""
    named = of if of is not None else directory
    node = directory.absolute()
    while not node.exists():
        if node.is_symlink():  # a dangling link: mkdir would fail on it
            raise UsageError(f"{option} {named}: {node} is a dangling symbolic link")
        node = node.parent
    if not node.is_dir():
        raise UsageError(f"{option} {named}: {node} is a file, not a directory")
    if not os.access(node, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {named}: {node} is not writable")


@contextmanager
def reading(path: Path) -> Iterator[None]:
    """The input boundary: an input that exhausts the recursion limit or memory while it is
    parsed, or fails to read, is unreadable (exit code 3), named, never a traceback."""
    try:
        yield
    except RecursionError:
        raise InputUnreadableError(f"{path}: nested too deeply to read") from None
    except MemoryError:
        raise InputUnreadableError(f"{path}: too large to read in the memory available") from None
    except OSError as exc:
        if exc.filename is None or Path(exc.filename) != path:
            raise  # not the input's: the command group reports it as an output error
        raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None


@contextmanager
def writing(path: Path, option: str) -> Iterator[None]:
    """The output boundary: a write that fails (disk full, path vanished) is exit code 2."""
    try:
        yield
    except OSError as exc:
        where = exc.filename if exc.filename is not None else path
        raise UsageError(f"{option} {where}: cannot write: {exc.strerror or exc}") from None
