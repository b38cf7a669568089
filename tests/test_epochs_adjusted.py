"""``profileshift epochs --method adjusted``: every pair of a many-series survey is
reduced by the adjustment with the errors of the initial data, exactly as
``reduce_survey(pair, method="adjusted")`` reduces that pair alone, and the
series recover an exact forward model's shifts."""

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_epochs import five_epoch_survey  # noqa: E402

from profileshift.commands.main import main  # noqa: E402
from profileshift.data import demo_epochs_path  # noqa: E402
from profileshift.input.crs import survey_grid_scale  # noqa: E402
from profileshift.input.epoch_survey import read_epoch_survey  # noqa: E402
from profileshift.method.dispatch import reduce_survey  # noqa: E402
from profileshift.method.epochs import reduce_epochs  # noqa: E402


def test_cli_offers_adjusted_and_reduces_each_pair_so(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["epochs", "--demo", "-o", str(out), "--method", "adjusted", "--no-pictures",
                 "--no-layers", "-q"]) == 0
    with open(out / "pairs.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["method"] for r in rows} == {"adjusted"}
    es = read_epoch_survey(demo_epochs_path())
    direct = [p for p in es.pairs if p.kind == "direct"]
    assert direct
    for p in direct:
        ref = reduce_survey(p.survey, method="adjusted", grid_scale=survey_grid_scale(p.survey))
        got = {r["id"]: r for r in rows if (r["reference_epoch"], r["current_epoch"],
                                             r["kind"]) == (p.reference, p.current, "direct")}
        assert sorted(got) == sorted(ref.columns["id"])
        for i, bid in enumerate(ref.columns["id"]):
            for c in ("dX_mm", "d_along_mm", "dZ_mm", "dE_mm", "dN_mm", "mp_dX_mm", "m_dX_mm"):
                v = ref.columns[c][i]
                if np.isfinite(v):
                    assert float(got[bid][c]) == pytest.approx(v, abs=6e-5), (bid, c)
                else:
                    assert got[bid][c] == ""
    # the rigorous run differs: the method did reach the pairs
    assert main(["epochs", "--demo", "-o", str(tmp_path / "rig"), "--no-pictures",
                 "--no-layers", "-q"]) == 0
    with open(tmp_path / "rig" / "pairs.csv", newline="", encoding="utf-8") as fh:
        rig = list(csv.DictReader(fh))
    assert [r["dX_mm"] for r in rig] != [r["dX_mm"] for r in rows]


def test_adjusted_series_recover_the_forward_model(tmp_path):
    truth = five_epoch_survey(tmp_path, sigma_mm=0.0, orientation_rad=0.0)
    res = reduce_epochs(read_epoch_survey(tmp_path / "survey.toml"), method="adjusted")
    assert {p["method"] for p in res.meta["pairs"]} == {"adjusted"}
    s = res.series
    n = 0
    for c, shifts in truth.items():
        for b, (dX, _, dZ) in shifts.items():
            i = np.flatnonzero((s["id"] == b) & (s["epoch"] == f"E{c}"))[0]
            assert s["dX_mm"][i] == pytest.approx(dX, abs=2e-3)
            assert s["dZ_mm"][i] == pytest.approx(dZ, abs=2e-3)
            n += 1
    assert n


def test_unknown_method_is_refused(capsys):
    with pytest.raises(SystemExit) as e:
        main(["epochs", "--demo", "-o", "unused", "--method", "exact"])
    assert e.value.code == 2
    assert "adjusted" in capsys.readouterr().err
