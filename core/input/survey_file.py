"""The survey file (TOML): parsed, with the line numbers its messages need.

tomllib gives no line numbers, so :class:`TomlText` finds them in the text;
:class:`Meta` makes errors that point into the file (``survey.toml, line 12,
key alignment[0].target: ...``) and :func:`get_value` reads a typed key.
"""

import datetime as _dt
import math
import os
import re
import sys

from .errors import SurveyError

__all__ = ["TomlText", "Meta", "get_value", "as_float", "load_toml", "iso_date"]


class TomlText:
    """The survey file's text, for the line numbers of its messages (split into
    lines on the first message only)."""

    def __init__(self, path, text):
        self.path = path
        self.text = text
        self._lines = None

    @property
    def lines(self):
        if self._lines is None:
            self._lines = self.text.splitlines()
        return self._lines

    def line_of(self, key, section=None, index=0):
        """1-based line of ``key =`` inside the ``index``-th ``[section]``/``[[section]]``."""
        start, count, end = 0, -1, len(self.lines)
        if section:
            pat = re.compile(r"^\s*\[\[?\s*" + re.escape(section) + r"\s*\]\]?\s*(#.*)?$")
            found = False
            for i, line in enumerate(self.lines):
                if pat.match(line):
                    count += 1
                    if count == index:
                        start, found = i, True
                        break
            if not found:
                return None
            for j in range(start + 1, len(self.lines)):
                if re.match(r"^\s*\[", self.lines[j]):
                    end = j
                    break
        if key is None:
            return start + 1
        kpat = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        for i in range(start, end):
            if kpat.match(self.lines[i]):
                return i + 1
        return start + 1 if section else None


class Meta:
    """Access to the survey metadata with errors that point into the TOML."""

    def __init__(self, data, name, text=None):
        self.data = data
        self.name = name
        self.text = text

    def error(self, message, key=None, section=None, index=0, label=None):
        line = self.text.line_of(key, section, index) if self.text else None
        label = label or (f"{section}[{index}].{key}" if section and key is not None
                          else (f"{section}.{key}" if section else key))
        return SurveyError(message, self.name, line, label)


def get_value(meta, d, key, kind, section=None, index=0, default=None, required=True):
    if not isinstance(d, dict):     # e.g. ``alignment = [1, 2]`` for [[alignment]] tables
        line = meta.text.line_of(None, section, index) if meta.text and section else None
        if line is None and meta.text and section:
            line = meta.text.line_of(section)          # ``section = [...]`` on one line
        raise SurveyError(f"expected a [[{section}]] table of keys, got {d!r}", meta.name,
                          line, f"{section}[{index}]" if section else None)
    if key not in d:
        if required and default is None:
            raise meta.error(f"missing key '{key}'", key if not section else None,
                             section, index, label=(f"{section}[{index}].{key}" if section
                                                    else key))
        return default
    v = d[key]
    if kind is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise meta.error(f"expected a number, got {v!r}", key, section, index)
        return as_float(v)
    if kind is str:
        if not isinstance(v, str) or not v.strip():
            raise meta.error(f"expected a non-empty string, got {v!r}", key, section, index)
        return v.strip()
    if kind is list:
        if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
            raise meta.error(f"expected a list of benchmark ids, got {v!r}", key, section,
                             index)
        return [s.strip() for s in v]
    return v


def as_float(v):
    """A TOML number as a float: an integer beyond the float range (TOML integers are
    unbounded here) as an infinity, as ``1e309`` reads, for the range checks to refuse
    (``float()`` raises OverflowError)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def load_toml(path):
    """Parse a survey TOML file: ``(data, text)``; SurveyError on any failure."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib  # type: ignore
    path = os.fspath(path)
    name = os.path.basename(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise SurveyError("survey file not found", path) from None
    except IsADirectoryError:
        raise SurveyError("expected a survey .toml file, got a folder", path) from None
    try:
        text = raw.decode("utf-8")
        if text.startswith("\ufeff"):      # a byte-order mark (Windows editors): as the CSVs
            text = text[1:]
        data = plain_toml(text)
        return (tomllib.loads(text) if data is None else data), text
    except UnicodeDecodeError as e:
        raise SurveyError(f"not UTF-8 text ({e.reason})", name) from None
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise SurveyError(f"not valid TOML: {e}", name, int(m.group(1)) if m else None) from None


_KEY = r"[A-Za-z0-9_-]+"
_STR = r"""(?:"[^"\\\x00-\x08\x0a-\x1f\x7f]*"|'[^'\x00-\x08\x0a-\x1f\x7f]*')"""
_CHARS = r"[^\x00-\x08\x0a-\x1f\x7f]"
_LINES = re.compile(rf"""^[ \t]*(?:
      \[\[[ \t]*({_KEY})[ \t]*\]\]
    | \[[ \t]*({_KEY})[ \t]*\]
    | ({_KEY})[ \t]*=[ \t]*(?:
          ({_STR})
        | ([+-]?(?:0|[1-9][0-9]*)(?:\.[0-9]+(?:[eE][+-]?[0-9]+)?|[eE][+-]?[0-9]+))
        | ([+-]?(?:0|[1-9][0-9]*))
        | (true|false)
        | (\[[^\]\n]*\])
      )
    )?[ \t]*(?:\#{_CHARS}*)?\r?$""", re.X | re.M)
_ARRAY = re.compile(rf"\[[ \t]*(?:{_STR}(?:[ \t]*,[ \t]*{_STR})*[ \t]*,?)?[ \t]*\]")
_ITEM = re.compile(_STR)


def plain_toml(text):
    """``tomllib.loads(text)`` for the plain TOML of survey files, read by one
    regular expression (tomllib takes seconds on a survey of ten thousand
    profiles); None for any text beyond that subset, which tomllib then reads
    (and judges).

    The subset: ``[table]`` and ``[[array of tables]]`` headers and ``key = value``
    lines with bare keys, where a value is a string without escapes, a decimal
    integer or float, a boolean, or a one-line array of such strings; comments;
    each table and key defined once.
    """
    lines = _LINES.findall(text)
    if len(lines) != text.count("\n") + 1 or "\r" in text.replace("\r\n", "\n"):
        return None                       # a line beyond the subset
    root, arrays = {}, set()
    current = root
    intern = sys.intern              # one str per key name, not one per line
    for aot, table, key, string, real, integer, boolean, array in lines:
        if key:
            key = intern(key)
            if key in current:
                return None
            if string:
                current[key] = string[1:-1]
            elif real:
                current[key] = float(real)
            elif integer:
                current[key] = int(integer)
            elif boolean:
                current[key] = boolean == "true"
            elif _ARRAY.fullmatch(array):
                current[key] = [s[1:-1] for s in _ITEM.findall(array)]
            else:
                return None
        elif aot:
            if aot in root and aot not in arrays:
                return None
            arrays.add(aot)
            current = {}
            root.setdefault(aot, []).append(current)
        elif table:
            if table in root:
                return None
            current = root[table] = {}
    return root


def iso_date(meta, d, key):
    v = get_value(meta, d, key, None, "epochs")
    if isinstance(v, (_dt.date,)):
        return v.isoformat()[:10]
    try:
        return _dt.date.fromisoformat(str(v)).isoformat()
    except ValueError:
        raise meta.error(f"expected an ISO date YYYY-MM-DD, got {v!r}", key, "epochs") from None
