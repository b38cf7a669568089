"""One error type for every bad input.

A :class:`SurveyError` renders as one line naming the file, the row and the
column and what was expected, e.g.::

    parallaxes.csv, row 12, column px_mm: expected a number, got 'l.25'

The CLI prints it and exits with status 2; the QGIS algorithms raise it as a
``QgsProcessingException`` with the same text.
"""

__all__ = ["SurveyError"]


class SurveyError(Exception):
    """Bad input, located as precisely as the source allows.

    Parameters
    ----------
    message : str
        What was expected (and what was found).
    file : str, optional
        File (or layer) name as the user knows it.
    row : int, optional
        1-based row: in a CSV the header is row 1, the first record row 2;
        in a TOML file the line number.
    column : str, optional
        Column (CSV) or key (TOML, e.g. ``alignment[0].target``).
    """

    def __init__(self, message, file=None, row=None, column=None):
        self.message = str(message)
        self.file = file
        self.row = row
        self.column = column
        super().__init__(self.__str__())

    def __str__(self):
        where = []
        if self.file:
            where.append(str(self.file))
        if self.row is not None:
            where.append(f"line {self.row}" if str(self.file or "").endswith(".toml")
                         else f"row {self.row}")
        if self.column:
            where.append(("key " if str(self.file or "").endswith(".toml") else "column ")
                         + str(self.column))
        head = ", ".join(where)
        text = f"{head}: {self.message}" if head else self.message
        return text.translate(_ONE_LINE)      # a cell or key quoted with its line breaks


#: Line breaks (and the other C0 controls but tab) as their escapes: the message is one
#: line whatever text of the input it quotes.
_ONE_LINE = {c: repr(chr(c))[1:-1] for c in (*range(0, 9), *range(10, 32), 0x7f, 0x85,
                                               0x2028, 0x2029)}
