"""Shared helpers for the core tests (run in the project's venv, no qgis)."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))            # tests/forward.py, the independent forward model
SHARED = HERE.parents[0].parent / "shared"
REALDATA = SHARED / "realdata"

import forward as fw  # noqa: E402


def reduce_site(site, out_dir, method="rigorous", grid_scale=1.0, **sim):
    """Simulate ``site`` into ``out_dir``, read it back and reduce it.

    Returns (results, truth, survey).
    """
    from profileshift import reduce_survey
    from profileshift import read_survey
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    truth = fw.simulate(site, out_dir, **sim)
    survey = read_survey(out_dir / "survey.toml")
    return reduce_survey(survey, method=method, grid_scale=grid_scale), truth, survey


def errors_vs_truth(res, truth, roles=("benchmark",)):
    """Arrays (ids, err_dX, err_dZ) of result minus truth for the given roles."""
    sel = np.isin(res["role"], roles)
    ids = res["id"][sel]
    tX = np.array([truth.benchmarks[i]["dX_mm"] for i in ids])
    tZ = np.array([truth.benchmarks[i]["dZ_mm"] for i in ids])
    return ids, res["dX_mm"][sel] - tX, res["dZ_mm"][sel] - tZ


@pytest.fixture
def demo_path():
    from profileshift import demo_survey_path
    return demo_survey_path()
