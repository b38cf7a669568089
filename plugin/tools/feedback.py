"""Progress, cancellation and messages: how an algorithm talks back to the user.

* :class:`Canceled` and :func:`progress_callback`: the core's ``progress``
  callables set the Processing progress and stop the work once the user cancels;
* :func:`one_line_errors`: the decorator of a ``processAlgorithm`` that turns
  the core's errors (the CLI's one-line messages) and a cancel into
  ``QgsProcessingException``s;
* :func:`bulk_work`: the garbage collector paused during bulk column work.
"""

import functools
import gc

from qgis.core import QgsProcessingException
from qgis.PyQt.QtCore import QCoreApplication

from ...core.input.errors import SurveyError

__all__ = ["Canceled", "progress_callback", "one_line_errors", "bulk_work",
           "CHUNK"]

CHUNK = 5000      # features per cancellation check and progress step


class Canceled(Exception):
    """Raised inside a computation when the user cancels."""


def progress_callback(feedback, lo, hi):
    """callable(fraction) for the core: sets progress in [lo, hi] and raises
    :class:`Canceled` once the user cancels."""

    def tick(fraction):
        if feedback is not None:
            if feedback.isCanceled():
                raise Canceled()
            feedback.setProgress(lo + (hi - lo) * float(fraction))

    return tick


def one_line_errors(*also):
    """Decorator of a ``processAlgorithm``: a :class:`SurveyError` (the CLI's
    one-line message naming file, row and column), a ``QgsProcessingException``
    and any exception of the types ``also`` become a fresh
    ``QgsProcessingException`` with that message, a :class:`Canceled` one
    saying that no output was written (the sinks have removed what they
    wrote).  No traceback reaches the user.

    The exception is raised with no traceback into the algorithm and with the
    call's arguments dropped: QGIS 3.22 keeps the exception of a Python
    ``processAlgorithm`` alive, and with it every frame of its traceback, whose
    locals hold the input and output layers (a GeoPackage layer deleted only
    after QGIS has exited crashes the interpreter)."""
    kinds = (SurveyError, QgsProcessingException) + tuple(also)

    def decorate(method):
        @functools.wraps(method)
        def run(*args, **kwargs):
            try:
                return method(*args, **kwargs)
            except kinds as e:
                message = str(e)
            except Canceled:
                message = QCoreApplication.translate("profileshift",
                                                     "Canceled: no output written")
            del args, kwargs
            raise QgsProcessingException(message)

        return run

    return decorate


def bulk_work(method):
    """Decorator of a ``processAlgorithm``: Python's cyclic garbage collector
    is paused while a survey's columns and cells are handled (they hold no
    reference cycles; on 10^5 benchmarks the collector's passes over those
    millions of objects cost about a tenth of the run), then restored."""

    @functools.wraps(method)
    def run(*args, **kwargs):
        was_enabled = gc.isenabled()
        gc.disable()
        try:
            return method(*args, **kwargs)
        finally:
            if was_enabled:
                gc.enable()

    return run
