"""The examples in the docstrings of the core run and print what they say.

Every core module with a ``>>>`` example is run through :mod:`doctest`: an
example that names an old module path or prints another value fails here.
"""

import doctest
import importlib
import pathlib

import pytest

CORE = pathlib.Path(__file__).resolve().parents[1] / "core"


def _modules_with_examples():
    names = []
    for path in sorted(CORE.rglob("*.py")):
        if ">>> " not in path.read_text(encoding="utf-8"):
            continue
        rel = path.relative_to(CORE).with_suffix("")
        parts = [p for p in rel.parts if p != "__init__"]
        names.append(".".join(["profileshift", *parts]))
    return names


MODULES = _modules_with_examples()


def test_examples_are_found():
    assert "profileshift.statistics.distributions" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name}: no example was run"
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"
