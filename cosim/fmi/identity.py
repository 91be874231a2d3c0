"""What an ``.fmu`` file is: checked as an FMI 2.0 archive before use, and identified by content.

:func:`check_fmu_file` opens the archive, checks every entry's CRC (a truncated or damaged zip fails
here, not later in the middle of a run), and parses ``modelDescription.xml``; :func:`fmu_identity` adds
the SHA-256 of the file, so that a result computed with an FMU can be reused only with that same FMU.
"""
import hashlib
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from cosim.errors import InputError

__all__ = ["FmuFileError", "check_fmu_file", "fmu_identity", "file_version", "FileVersionCache"]


class FmuFileError(InputError):
    """A file given as an FMU is missing, not a zip archive, damaged, or has no readable model description."""


def check_fmu_file(path):
    """The model description's root attributes of an FMU file, after checking the archive.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    dict
        The attributes of ``fmiModelDescription`` (``fmiVersion``, ``modelName``, ``guid``, ...).

    Raises
    ------
    FmuFileError
        Naming the file and what is wrong with it (missing, not a zip archive, a damaged entry, no
        modelDescription.xml, XML that does not parse, no fmiModelDescription with a guid).

    Examples
    --------
    >>> check_fmu_file("no/such.fmu")
    Traceback (most recent call last):
    ...
    cosim.fmi.identity.FmuFileError: no/such.fmu: no such file
    """
    path = Path(path)
    if not path.is_file():
        raise FmuFileError(f"{path}: no such file")
    try:
        with zipfile.ZipFile(path) as archive:
            damaged = archive.testzip()
            if damaged is not None:
                raise FmuFileError(f"{path}: the archive's entry {damaged} is damaged (CRC mismatch)")
            try:
                text = archive.read("modelDescription.xml")
            except KeyError:
                raise FmuFileError(f"{path}: the archive has no modelDescription.xml") from None
    except (zipfile.BadZipFile, EOFError, OSError) as error:  # not a zip, truncated, unreadable
        raise FmuFileError(f"{path}: not a readable FMU archive ({error})") from error
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise FmuFileError(f"{path}: modelDescription.xml does not parse ({error})") from error
    if root.tag != "fmiModelDescription" or not root.get("guid"):
        raise FmuFileError(f"{path}: modelDescription.xml has no fmiModelDescription element with a guid")
    return dict(root.attrib)


def fmu_identity(path):
    """What identifies an FMU file's content: its model name, GUID and SHA-256.

    Returns
    -------
    dict
        ``{"model": modelName, "guid": guid, "sha256": hex digest of the file}``.

    Raises
    ------
    FmuFileError
        As :func:`check_fmu_file`.
    """
    attributes = check_fmu_file(path)
    return {"model": attributes.get("modelName"), "guid": attributes["guid"],
            "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest()}


def file_version(path):
    """``(resolved path, size, modification time in ns)``: a key of the file's content for caches that
    keep what was computed from a file for as long as the file stays as it is."""
    path = Path(path).resolve()
    status = path.stat()
    return str(path), status.st_size, status.st_mtime_ns


class FileVersionCache:
    """What was computed from a file, kept while the file stays as it is (:func:`file_version`), for one
    process; at most ``limit`` files (then it starts afresh).

    Examples
    --------
    >>> cache = FileVersionCache(limit=8)
    >>> cache.get(__file__, lambda: 1), cache.get(__file__, lambda: 2)
    (1, 1)
    """

    def __init__(self, limit=256):
        self._limit = limit
        self._values = {}

    def get(self, path, compute):
        """The value for ``path``: ``compute()`` on the first call for this version of the file (on
        every call for a missing file, which has no version: ``compute`` then says what is wrong)."""
        try:
            key = file_version(path)
        except FileNotFoundError:
            return compute()
        if key not in self._values:
            if len(self._values) >= self._limit:
                self._values.clear()
            self._values[key] = compute()
        return self._values[key]
