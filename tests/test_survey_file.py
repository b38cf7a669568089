"""survey.toml read by one regular expression gives what tomllib gives, or leaves the
text to tomllib: on the bundled surveys, a generated one, and randomly edited lines
(including every kind of invalid TOML, which tomllib must judge)."""

import random
import sys
from pathlib import Path

import pytest

from profileshift import demo_epochs_path, demo_survey_path
from profileshift.input.errors import SurveyError
from profileshift.input.survey_file import load_toml, plain_toml

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import survey_generator  # noqa: E402


def _tomllib(text):
    try:
        return ("ok", tomllib.loads(text))
    except tomllib.TOMLDecodeError:
        return ("error",)


def _same_or_left(text):
    got = plain_toml(text)
    want = _tomllib(text)
    if got is not None:
        assert want == ("ok", got), text
    return got is not None


def test_survey_files_are_read_by_the_expression(tmp_path):
    gen = survey_generator.write_survey(str(tmp_path / "g"), 30, photographed=(3, 3, 2))
    for path in (demo_survey_path(), gen):
        text = Path(path).read_text(encoding="utf-8")
        assert _same_or_left(text), path          # plain TOML: the fast route
        data, _ = load_toml(path)
        assert data == tomllib.loads(text)
    # inline tables (the many-series demo) are beyond the subset: tomllib reads them
    text = Path(demo_epochs_path()).read_text(encoding="utf-8")
    assert plain_toml(text) is None and load_toml(demo_epochs_path())[0] == tomllib.loads(text)


EDITS = [
    'x = "a\\"b"', "x = 'lit'", 'x = "tab\there"', "x = 1_000", "x = 01", "x = +0",
    "x = -0.0", "x = 1e5", "x = 1E-2", "x = .5", "x = 5.", "x = inf", "x = nan",
    "x = true", "x = True", "x = [\"a\", 'b',]", "x = []", "x = [1, 2]", "x = [\"a\"",
    "x = { a = 1 }", "x = 1979-05-27", 'x = """multi"""', "a.b = 1", '"quoted" = 1',
    "x = 1 # comment", "# only a comment", "", "   ", "[tables]", "[[profile]]",
    "[ camera ]", "[camera]", "[a.b]", "x =", "= 1", "x = \"unclosed", "x = 1 1",
    "focal_length_mm = 190.0", "x = \"é\"", "x = \"\x01\"", "x = 2\r", "\ufeffx = 1",
    "name = \"dup\"", "[[epochs]]", "x = 9223372036854775808", "x = -",
]


def test_random_edits_are_read_the_same_or_left_to_tomllib():
    rng = random.Random(13)
    base = Path(demo_survey_path()).read_text(encoding="utf-8").splitlines()
    fast = 0
    for _ in range(600):
        lines = list(base)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(lines) + 1)
            if rng.random() < 0.5 and i < len(lines):
                lines[i] = rng.choice(EDITS)
            else:
                lines.insert(i, rng.choice(EDITS))
        text = rng.choice(["\n", "\r\n"]).join(lines) + rng.choice(["", "\n"])
        fast += _same_or_left(text)
    assert fast > 100           # the expression does read most of them


def test_invalid_toml_keeps_its_message(tmp_path):
    p = tmp_path / "survey.toml"
    p.write_text('format = "profileshift/1"\nname = "x"\nname = "y"\n', encoding="utf-8")
    with pytest.raises(SurveyError, match=r"survey.toml, line 3: not valid TOML"):
        load_toml(p)
