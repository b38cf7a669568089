"""Input files as files: their SHA-256 for the lineage (standard library only)."""

import hashlib

__all__ = ["sha256"]


def sha256(path):
    """Hex SHA-256 of the file at ``path``, read in blocks of 1 MiB."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
