"""Reproducible zip archives (FMUs, SSP files): sorted entries, fixed timestamps, unix permissions.

The same inputs give the same bytes, so an FMU's GUID and hash identify what it contains.
"""
import zipfile
from pathlib import Path

__all__ = ["write_zip", "write_zip_entries"]

_FIXED_DATE = (1980, 1, 1, 0, 0, 0)


def write_zip_entries(entries, target):
    """Write ``(archive name, bytes)`` pairs to ``target`` (sorted; atomically, via a .partial file).

    Files under a ``binaries/`` folder are marked executable.

    Returns
    -------
    pathlib.Path
        ``target``.
    """
    target = Path(target)
    partial = target.with_name(target.name + ".partial")
    with zipfile.ZipFile(partial, "w") as archive:
        for name, data in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            executable = name.startswith("binaries/") or "/binaries/" in name
            info.external_attr = (0o755 if executable else 0o644) << 16
            info.create_system = 3  # unix, so the permissions above are honoured
            archive.writestr(info, data, compresslevel=9)
    partial.replace(target)
    return target


def write_zip(source_dir, target):
    """Zip every file below ``source_dir`` to ``target`` (see :func:`write_zip_entries`)."""
    source_dir = Path(source_dir)
    files = (p for p in source_dir.rglob("*") if p.is_file())
    return write_zip_entries([(p.relative_to(source_dir).as_posix(), p.read_bytes()) for p in files], target)
