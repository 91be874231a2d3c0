"""Results kept on disk between runs (sweep cases, reproduce's runs), reused only when they match.

A stored result is reused only if it was computed from the same inputs (the case's settings, the
FMUs' identity, the result format); a file that cannot be what its name says (truncated, not the
schema, another case's content under this name) is named in a :class:`ResultFileWarning` and
computed again. Files are written through a ``.partial`` file and renamed, so a killed run leaves
either the whole file or none.
"""
import hashlib
import json
import os
import warnings
from pathlib import Path

__all__ = ["ResultFileWarning", "plain", "read_json", "write_json", "warn_bad_file", "file_sha256"]


class ResultFileWarning(UserWarning):
    """A stored result file is unreadable or not what its name says; it is computed again."""


def read_json(path):
    """The JSON content of ``path`` and None, or None and what is wrong (unreadable, not JSON).

    Examples
    --------
    >>> read_json("no/such/file.json")[0] is None
    True
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        return None, f"cannot be read ({error})"
    try:
        return json.loads(text), None
    except (ValueError, RecursionError) as error:  # truncated, not JSON, absurdly nested
        return None, f"is not valid JSON ({error})"


def write_json(path, data):
    """Write ``data`` as JSON to ``path`` atomically (through ``path.partial``)."""
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(data), encoding="utf-8")
    os.replace(partial, path)


def warn_bad_file(path, problem):
    """Warn (one line: the file and what is wrong) that a stored result is computed again."""
    warnings.warn(f"{path}: {problem}; computing it again", ResultFileWarning, stacklevel=2)


def plain(value):
    """``value`` as JSON has it: complex numbers as [re, im], tuples as lists (for comparisons with
    what a file holds).

    Examples
    --------
    >>> plain({"poles": (-3 + 1j, -900.0)})
    {'poles': [[-3.0, 1.0], -900.0]}
    """
    if isinstance(value, complex):
        return [value.real, value.imag]
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def file_sha256(path):
    """The SHA-256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
