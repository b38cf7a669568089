"""Commands: the ``profileshift`` command line.

* :mod:`.main`: the parser and the exit status (2 on bad input, one line);
* :mod:`.options`: shared options (outputs, progress);
* :mod:`.run`: ``run``, ``demo``, ``check``;
* :mod:`.epochs`: ``epochs`` (many series);
* :mod:`.stereo`: ``stereo`` (stereopairs);
* :mod:`.measure`: ``measure`` (pseudo-parallaxes from images) and the
  measuring options of ``run``;
* :mod:`.report`: ``report`` (report.html, report.pdf).

May import every other layer; nothing imports it.  Imports at module level
stay light (no numpy), so that ``profileshift --help`` starts fast.
"""
