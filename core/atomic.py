"""Atomic output: write to a temporary file beside the target, then rename.

An interrupted run leaves either the previous file or the new one, never a
broken file.  Inputs are never overwritten.
"""

import os
import tempfile

from .errors import SurveyError

__all__ = ["prepare_outdir", "write_atomic", "check_not_input"]


def check_not_input(path, inputs):
    """Refuse an output path that is one of the inputs."""
    rp = os.path.realpath(path)
    for p in inputs:
        if p and os.path.exists(p) and os.path.realpath(p) == rp:
            raise SurveyError("the output would overwrite an input; choose another folder",
                              path)


def prepare_outdir(outdir, names, overwrite, inputs=()):
    """Create ``outdir`` and check that ``names`` may be written there."""
    if os.path.exists(outdir) and not os.path.isdir(outdir):
        raise SurveyError("the output path exists and is not a folder", outdir)
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as e:
        raise SurveyError(f"cannot create the output folder ({e.strerror})", outdir) from None
    if not os.access(outdir, os.W_OK | os.X_OK):
        raise SurveyError("the output folder is not writable", outdir)
    for n in names:
        p = os.path.join(outdir, n)
        check_not_input(p, inputs)
        if os.path.exists(p) and not overwrite:
            raise SurveyError(f"'{n}' exists already; pass --overwrite to replace it", outdir)


def write_atomic(path, writer):
    """Call ``writer(tmp_path)`` then rename the finished file to ``path``.

    ``writer`` may also be bytes or str (written as UTF-8).
    """
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".part",
                               dir=d)
    os.close(fd)
    try:
        if callable(writer):
            os.unlink(tmp)
            writer(tmp)
        else:
            data = writer.encode("utf-8") if isinstance(writer, str) else writer
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as e:
        _remove(tmp)
        raise SurveyError(f"cannot write the output ({e.strerror or e})", path) from None
    except BaseException:
        _remove(tmp)
        raise


def _remove(p):
    try:
        os.unlink(p)
    except OSError:
        pass
