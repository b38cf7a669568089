"""Input files as files: their SHA-256 for the lineage (standard library only)."""

import hashlib
import os

__all__ = ["sha256", "not_a_file"]


def sha256(path):
    """Hex SHA-256 of the file at ``path``, read in blocks of 1 MiB."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def not_a_file(what, rel, path, base):
    """Why ``path`` (``rel`` as the survey names it) is no file: a folder, or not found."""
    if os.path.isdir(path):
        return f"{what} '{rel}' is a folder: expected a file"
    return f"{what} '{rel}' not found (looked in {base})"
