"""Survey files in Processing: which algorithm runs which format version.

"Run a survey file" reduces the two-epoch format ``profileshift/1``; a
many-series file (``profileshift/2``) is run by "Run a many-series survey
file", and the message says so (the CLI's says ``profileshift epochs``).
A format the core does not know is named as such before any table is read
(the core reads the tables first and would report a missing ``[tables]``).
"""

import os

from ...core.input import survey as core_survey
from ...core.input.epoch_survey import FORMAT as MANY_SERIES_FORMAT
from ...core.input.model import FORMATS
from ...core.input.survey_file import Meta, TomlText, load_toml

__all__ = ["EPOCHS_ALGORITHM", "MANY_SERIES_FORMAT", "check_format", "read_two_epoch_survey"]

#: the algorithm of many-series survey files (its display name and id)
EPOCHS_ALGORITHM = ('"Run a many-series survey file"', "profileshift:runepochs")


def check_format(path, many_series=True):
    """The ``format`` of the survey file at ``path`` (a missing key is
    ``profileshift/1``, as in the core); SurveyError located at that key for a
    format the core does not read, or, without ``many_series``, for a
    ``profileshift/2`` file (naming the algorithm that runs it)."""
    data, text = load_toml(path)
    fmt = data.get("format", FORMATS[0])
    meta = Meta(data, os.path.basename(path), TomlText(path, text))
    if fmt == MANY_SERIES_FORMAT and not many_series:
        raise meta.error("this is a many-series survey (format profileshift/2): run it with "
                         "%s (%s)" % EPOCHS_ALGORITHM, "format")
    known = tuple(FORMATS) + ((MANY_SERIES_FORMAT,) if many_series else ())
    if fmt not in known:
        raise meta.error(f"unknown format {fmt!r}: expected one of {', '.join(known)}",
                         "format")
    return fmt


def read_two_epoch_survey(path):
    """The core's ``read_survey`` of a ``profileshift/1`` file, its format
    checked first (:func:`check_format`)."""
    check_format(path, many_series=False)
    return core_survey.read_survey(path)
