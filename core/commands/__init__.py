"""Commands: the ``profileshift`` command line.

* :mod:`.main`: the parser and the exit status (2 on bad input, one line);
* :mod:`.options`: shared options (outputs, progress);
* :mod:`.run`: ``run``, ``demo``, ``check``;
* :mod:`.epochs`: ``epochs`` (many series);
* :mod:`.stereo`: ``stereo`` (stereopairs).

May import every other layer; nothing imports it.  Imports at module level
stay light (no numpy), so that ``profileshift --help`` starts fast.
"""
