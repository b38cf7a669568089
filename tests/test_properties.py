"""Property tests: random alignments and shifts, forward model then reduction."""

import tempfile

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import errors_vs_truth, fw, reduce_site

geometry = st.fixed_dictionaries({
    "D": st.floats(40.0, 300.0),
    "azimuth": st.floats(0.0, 360.0, exclude_max=True),
    "slope": st.floats(-0.12, 0.12),
    "n": st.integers(1, 6),
    "shift": st.floats(0.0, 500.0),
    "base": st.floats(0.0, 100.0),
    "dh": st.floats(-250.0, 250.0),
    "seed": st.integers(0, 2 ** 32 - 1),
})


def _site(g):
    rng = np.random.default_rng(g["seed"])
    n = g["n"]
    d = np.sort(rng.uniform(8.0, 0.95 * g["D"], n))
    shifts = {f"B{i + 1}": tuple(rng.uniform(-g["shift"], g["shift"], 3)) for i in range(n)}
    shifts["S"] = tuple(rng.uniform(-g["base"], g["base"], 3))
    shifts["O"] = tuple(rng.uniform(-g["base"], g["base"], 3))
    return fw.straight_site(target_distance_m=g["D"], benchmark_distances_m=list(d),
                            offsets_m=list(rng.uniform(-0.1, 0.1, n) * d),
                            heights_m=list(rng.uniform(-2, 2, n)), slope=g["slope"],
                            azimuth_deg=g["azimuth"], shifts_mm=shifts, controls=(),
                            instrument_height_change_mm=g["dh"])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(geometry)
def test_round_trip_rigorous(g):
    with tempfile.TemporaryDirectory() as d:
        res, truth, _ = reduce_site(_site(g), d, "rigorous")
    _, eX, eZ = errors_vs_truth(res, truth)
    assert np.abs(eX).max() < 1e-3 and np.abs(eZ).max() < 1e-3


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(geometry)
def test_rigid_motion_of_everything_is_recovered(g):
    """S, O and every benchmark move by one vector: each benchmark's shift is that vector."""
    site = _site(g)
    v = tuple(np.random.default_rng(g["seed"] + 1).uniform(-200, 200, 3))
    site.shifts_mm = {b.id: v for b in site.benchmarks}
    with tempfile.TemporaryDirectory() as d:
        res, truth, _ = reduce_site(site, d, "rigorous")
    b = res["role"] == "benchmark"
    np.testing.assert_allclose(res["dE_mm"][b], v[0], atol=1e-3)
    np.testing.assert_allclose(res["dN_mm"][b], v[1], atol=1e-3)
    np.testing.assert_allclose(res["dH_mm"][b], v[2], atol=1e-3)
