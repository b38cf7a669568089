"""``pip install profileshift`` alone gives every CLI output.

Builds the wheel, installs it with no extras into a fresh venv (packages from
PyPI; pip's cache makes a rerun quick, about 25 s in all) and runs
``profileshift demo`` to every output: results.csv, the GeoPackage, GeoJSON and
shapefiles, the pictures, and the many-series demo.  Skipped only when PyPI
cannot be reached.
"""

import os
import socket
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pypi_reachable():
    try:
        socket.create_connection(("pypi.org", 443), timeout=5).close()
        return True
    except OSError:
        return False


def _run(cmd, **kw):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert p.returncode == 0, f"{' '.join(map(str, cmd))}\n{p.stdout}\n{p.stderr}"
    return p


@pytest.mark.skipif(not _pypi_reachable(), reason="PyPI cannot be reached")
def test_the_wheel_alone_runs_the_demo_to_every_output(tmp_path):
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", wheels, ROOT])
    (wheel,) = wheels.glob("profileshift-*.whl")
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    bin_dir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    py = bin_dir / "python"
    _run([py, "-m", "pip", "install", "-q", "--prefer-binary", wheel])
    # no extras: neither the test tools nor anything else beyond the dependencies
    _run([py, "-c", "import importlib.util as u, sys; "
                    "sys.exit(u.find_spec('pytest') is not None)"])
    exe = bin_dir / "profileshift"
    _run([exe, "--help"])
    out = tmp_path / "demo"
    p = _run([exe, "demo", "-o", out, "--format", "csv,gpkg,geojson,shp"], cwd=tmp_path)
    assert "Traceback" not in p.stderr
    written = [Path(line[len("wrote "):]) for line in p.stdout.splitlines()
               if line.startswith("wrote ")]
    for f in written:
        assert f.is_file() and f.stat().st_size > 0, f
    names = {f.relative_to(out).as_posix() for f in written}
    for name in ("results.csv", "results.gpkg", "benchmarks.geojson", "vectors.geojson",
                 "benchmarks.shp", "map.png", "epochs/series.csv", "epochs/velocities.csv",
                 "epochs/epochs.gpkg", "epochs/history_P1.png"):
        assert name in names, (name, sorted(names))
    assert any(n.startswith("profile") and n.endswith(".png") for n in names), names
    header = (out / "results.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("id,profile,alignment,role,")
