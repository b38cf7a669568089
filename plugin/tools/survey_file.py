"""Survey files in Processing: which algorithm runs which format version.

"Run a survey file" reduces the two-epoch format ``profileshift/1``; a
many-series file (``profileshift/2``) is run by "Run a many-series survey
file", and the message says so (the CLI's says ``profileshift epochs``).
"""

import os

from ...core.input import survey as core_survey
from ...core.input.survey_file import Meta, TomlText, load_toml

__all__ = ["EPOCHS_ALGORITHM", "read_two_epoch_survey"]

#: the algorithm of many-series survey files (its display name and id)
EPOCHS_ALGORITHM = ('"Run a many-series survey file"', "profileshift:runepochs")


def read_two_epoch_survey(path):
    """The core's ``read_survey`` of a ``profileshift/1`` file; a ``profileshift/2``
    file gets the one-line message naming the algorithm that runs it
    (SurveyError, located at the file's ``format`` key)."""
    data, text = load_toml(path)
    if data.get("format") == "profileshift/2":
        meta = Meta(data, os.path.basename(path), TomlText(path, text))
        raise meta.error("this is a many-series survey (format profileshift/2): run it with "
                         "%s (%s)" % EPOCHS_ALGORITHM, "format")
    return core_survey.read_survey(path)
