"""Exact, independent forward model of a phototheodolite displacement survey.

This module simulates a survey in the ``profileshift/1`` format (see
``FORMAT.md``) from a site description and the true shifts of its benchmarks,
and returns the truth the reduction must recover.  It uses numpy only and
deliberately imports nothing from the ``profileshift`` package: it is the
independent reference the reduction is tested against.

Geometry (exact, nothing is linearised)
---------------------------------------
* The simulator works in *ground* metres in a local east-north-up frame whose
  origin is the site origin ``(E0, N0)`` (default: the first benchmark).  With a
  grid scale factor ``k`` (``Site.grid_scale``) ground distances are grid
  distances divided by ``k``: ``e_ground = (E - E0) / k``.  Heights are not
  scaled.  Map coordinates written to ``benchmarks.csv`` are the input ones;
  geodetic plan shifts are written in grid millimetres (``k`` times the ground
  shift), height shifts unscaled; taping is ground; the truth is ground mm.
* Alignment frame (fixed by the reference epoch): origin ``C0 = S0 + (0, 0, h)``
  with ``h`` the instrument height; ``along`` the horizontal unit vector from S0
  to O0; ``across = (along_N, -along_E, 0)`` (to the RIGHT looking from S to O);
  ``up = (0, 0, 1)``.  Frame coordinates ``X = (P-C0).across``,
  ``Y = (P-C0).along``, ``Z = (P-C0).up``.
* Cameras: reference centre ``C0``; current centre
  ``C1 = S1 + (0, 0, h + dh/1000)`` with ``S1 = S0 + true station shift`` and
  ``dh`` = ``instrument_height_change_mm``.  Camera axes ``x_cam`` right,
  ``y_cam`` forward (optical axis), ``z_cam`` up (a right-handed triad, like
  E, N, U).  The ideal orientation has a horizontal optical axis pointing
  horizontally at the target of that epoch (O0 resp. ``O1 = O0 + shift``):
  ``R_ideal = [right | forward | up]`` (columns, in ENU).
* Orientation errors of plate k in an epoch: ``R = R_ideal @ R_err`` with
  ``R_err = Rz(eps) @ Rx(omega) @ Ry(kappa)``, all ordinary right-handed
  rotation matrices about the camera axes (see :func:`rotation_error`):

  - ``eps`` (azimuth residual, about z_cam): positive turns the optical axis to
    the LEFT (counter-clockwise seen from above, grid azimuth decreases);
  - ``omega`` (tilt, about x_cam): positive tilts the optical axis UP;
  - ``kappa`` (swing, about y_cam): positive lowers the right-hand side of the
    camera; the image turns counter-clockwise on the positive print.

* Collinearity: ``q = R.T @ (P - C)``, raw image ``x = f q_x / q_y``,
  ``z = f q_z / q_y`` (mm, positive print looking from S to O).  The reference
  plate uses ``f``, the current plate ``f + focal_length_change_mm``.

Effect of the angles on image coordinates (first order, raw coordinates x, z
of the point; *relative* means the point minus the target O, with O near the
image centre so that its own x, z are small):

======  ===========================  ===================================
angle   raw image change             relative (point minus O) change
======  ===========================  ===================================
eps     dx = +f eps + eps x^2/f,     dx = +eps (x^2 - x_O^2)/f,
        dz = +eps x z / f            dz = +eps (x z - x_O z_O)/f
omega   dz = -f omega - omega z^2/f, dz = -omega (z^2 - z_O^2)/f,
        dx = -omega x z / f          dx = -omega (x z - x_O z_O)/f
kappa   dx = -kappa z, dz = +kappa x dx = -kappa (z - z_O),
                                     dz = +kappa (x - x_O)
df      dx = x df/f, dz = z df/f     dz = (z - z_O) df/f (likewise x)
======  ===========================  ===================================

An error on the current plate enters a pseudo-parallax with its sign, one on
the reference plate with the opposite sign.

Stereocomparator
----------------
Each plate pair k has a comparator offset ``(tx_k, tz_k)`` (mm) between the
current and the reference plate.  Pseudo-parallax of a point on plate k:
``px = (x_cur + tx_k) - x_ref``, ``pz`` likewise, plus Gaussian pointing noise
(independent per pointing row) and optional gross errors.  The reference image
coordinates written (``x_mm``, ``z_mm``) are the raw reference coordinates minus
the raw reference coordinates of the target O on that plate.

Random numbers
--------------
All random draws come from one ``numpy.random.Generator`` in a fixed order
(per alignment: orientation angles, comparator offsets; then pointing noise
row by row; then geodetic noise; then taping noise), so a seed reproduces a
survey exactly.

Example
-------
>>> import numpy as np
>>> site = straight_site(target_distance_m=150.0)
>>> truth = simulate(site, "/tmp/survey", rng=np.random.default_rng(1))
>>> truth.benchmarks["B1"]["dX_mm"]   # doctest: +SKIP
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

__all__ = [
    "Benchmark",
    "AlignmentSpec",
    "Profile",
    "Site",
    "Frame",
    "Truth",
    "rotation_error",
    "camera_rotation",
    "project",
    "horizontal_axes",
    "frame_to_map",
    "simulate",
    "straight_site",
    "random_site",
    "BENCHMARK_COLUMNS",
    "GEODETIC_COLUMNS",
    "TAPING_COLUMNS",
    "PARALLAX_COLUMNS",
    "TRUTH_COLUMNS",
]

BENCHMARK_COLUMNS = ["id", "profile", "alignment", "E_m", "N_m", "H_m"]
GEODETIC_COLUMNS = ["id", "dE_mm", "dN_mm", "dH_mm", "m_plan_mm", "m_H_mm"]
TAPING_COLUMNS = ["id", "d_along_mm", "m_along_mm"]
PARALLAX_COLUMNS = ["alignment", "plate", "id", "pass", "x_mm", "z_mm", "px_mm", "pz_mm"]
TRUTH_COLUMNS = [
    "id", "profile", "alignment", "role",
    "dX_mm", "d_along_mm", "dZ_mm", "dE_mm", "dN_mm", "dH_mm",
    "X_m", "Y_m", "Z_m", "x_ref_mm", "z_ref_mm",
]


# --------------------------------------------------------------------------
# Site description
# --------------------------------------------------------------------------
@dataclass
class Benchmark:
    """A benchmark (reference epoch).

    Parameters
    ----------
    id, profile : str
        Benchmark id (unique) and profile line id.
    E, N : float
        Reference map (grid) coordinates, metres.
    H : float
        Reference height of the photographed mark centre, metres.
    alignment : str
        Partial alignment in which it is photographed; ``""`` for a benchmark
        that is only a station and/or target.
    m_plan_mm, m_H_mm : float
        Standard errors of its geodetic shift (plan per axis, height), mm; used
        for ``geodetic.csv`` (stations, targets, controls) and its noise.
    m_along_mm : float or None
        Standard error of the taped along-line displacement, mm.  ``None``:
        1:10 000 of the horizontal ground distance from the station.
    """

    id: str
    profile: str
    E: float
    N: float
    H: float
    alignment: str = ""
    m_plan_mm: float = 0.5
    m_H_mm: float = 0.5
    m_along_mm: Optional[float] = None


@dataclass
class AlignmentSpec:
    """A partial alignment and its plates.

    Parameters
    ----------
    id, profile : str
        Alignment id and its profile line.
    station, target : str
        Benchmark ids of S (camera centred over it) and O (image origin).
    controls : sequence of str
        Benchmarks whose shifts are known from geodesy (pointed on every plate).
    instrument_height_m : float
        Projection centre above S's height in the reference epoch, m.
    instrument_height_change_mm : float
        Current minus reference instrument height, mm (true, and written).
    focal_length_change_mm : float
        TRUE change of f, current minus reference, mm.
    focal_length_change_declared_mm : float or None
        Value written to survey.toml; ``None`` writes the true value.
    n_plates : int
        Plates per series (plate pairs), numbered 1..n_plates.
    orientation_rad : array_like or None
        Orientation errors, shape ``(2, n_plates, 3)``: ``[epoch][plate]
        [eps, omega, kappa]`` with epoch 0 = reference, 1 = current, radians.
        ``None``: drawn from ``N(0, orientation_sigma_rad)``.
    orientation_sigma_rad : float or sequence of 3 floats
        Standard deviation(s) of (eps, omega, kappa) when drawn, radians.
    comparator_offset_mm : array_like or None
        Comparator offsets ``(tx, tz)`` per plate pair, shape ``(n_plates, 2)``,
        mm.  ``None``: drawn uniformly in ``[-max, max]``.
    comparator_offset_max_mm : float
        Half-width of the uniform draw of comparator offsets, mm.
    """

    id: str
    profile: str
    station: str
    target: str
    controls: Sequence[str] = ()
    instrument_height_m: float = 1.5
    instrument_height_change_mm: float = 0.0
    focal_length_change_mm: float = 0.0
    focal_length_change_declared_mm: Optional[float] = None
    n_plates: int = 8
    orientation_rad: Optional[np.ndarray] = None
    orientation_sigma_rad: Union[float, Sequence[float]] = 0.0
    comparator_offset_mm: Optional[np.ndarray] = None
    comparator_offset_max_mm: float = 2.0


@dataclass
class Profile:
    """A profile line; ``common_line`` = (first id, last id) or ``None``."""

    id: str
    common_line: Optional[Tuple[str, str]] = None


@dataclass
class Site:
    """Everything the simulator needs.

    Parameters
    ----------
    benchmarks : list of Benchmark
    alignments : list of AlignmentSpec
    shifts_mm : mapping id -> (dE, dN, dH)
        True shifts, current minus reference, map frame, GROUND millimetres.
        Missing ids are stable.
    profiles : list of Profile or None
        ``None``: one Profile per distinct ``Benchmark.profile``, no common line.
    name, crs : str
        Survey name and projected CRS written to survey.toml.
    epochs : (str, str)
        ISO dates of the reference and current series.
    focal_length_mm : float
        Reference principal distance f, mm.
    grid_scale : float
        Grid scale factor k: grid distance = k * ground distance.
    origin_EN : (float, float) or None
        Site origin (E0, N0) of the internal ground frame; ``None``: the
        first benchmark.
    """

    benchmarks: List[Benchmark]
    alignments: List[AlignmentSpec]
    shifts_mm: Mapping[str, Sequence[float]] = field(default_factory=dict)
    profiles: Optional[List[Profile]] = None
    name: str = "Simulated survey"
    crs: str = "EPSG:32635"
    epochs: Tuple[str, str] = ("1977-10-05", "1978-03-21")
    focal_length_mm: float = 190.0
    grid_scale: float = 1.0
    origin_EN: Optional[Tuple[float, float]] = None

    def benchmark(self, bid: str) -> Benchmark:
        for b in self.benchmarks:
            if b.id == bid:
                return b
        raise KeyError(bid)


@dataclass
class Frame:
    """Reference-epoch alignment frame (ground, local ENU metres).

    Attributes
    ----------
    origin : ndarray (3,)
        C0 in the simulator's local ground frame (m).
    origin_map : (E, N, H)
        C0 in map coordinates (grid E, N; H), m.
    across, along, up : ndarray (3,)
        Unit vectors in local ENU.
    """

    alignment: str
    origin: np.ndarray
    origin_map: Tuple[float, float, float]
    across: np.ndarray
    along: np.ndarray
    up: np.ndarray

    def coords(self, p: np.ndarray) -> np.ndarray:
        """Frame coordinates (X, Y, Z) in m of a local ground point p."""
        d = np.asarray(p, float) - self.origin
        return np.array([d @ self.across, d @ self.along, d @ self.up])

    def components(self, v: np.ndarray) -> np.ndarray:
        """(across, along, up) components of a vector v (any unit)."""
        v = np.asarray(v, float)
        return np.array([v @ self.across, v @ self.along, v @ self.up])


@dataclass
class Truth:
    """What the reduction must recover.

    Attributes
    ----------
    benchmarks : dict id -> dict
        Keys ``profile, alignment, role, dX_mm, d_along_mm, dZ_mm`` (in the
        frame of the benchmark's own ``alignment``; NaN where it has none),
        ``dE_mm, dN_mm, dH_mm`` (map frame, ground), ``X_m, Y_m, Z_m`` (its
        reference frame coordinates, NaN without alignment), ``x_ref_mm,
        z_ref_mm`` (ideal relative reference image coordinates, no errors).
        ``role`` is ``station``/``target``/``control``/``benchmark`` (the
        first that applies in that order of precedence: control, benchmark,
        station, target).
    frames : dict alignment id -> Frame
    points : dict (alignment id, benchmark id) -> dict
        Same keys as above for every point related to an alignment (station,
        target, controls, photographed benchmarks), in that alignment's frame;
        ``role`` is the role in that alignment.
    plates : dict alignment id -> dict
        ``orientation_rad`` (2, n, 3) and ``comparator_offset_mm`` (n, 2) used.
    grid_scale : float
    image_xz : dict (alignment id, plate number, benchmark id) -> (x_ref, z_ref, x_cur, z_cur)
        Raw image coordinates (mm, origin at the principal point, no comparator
        offset) of every pointed point on the reference and current plates.
    """

    benchmarks: Dict[str, dict]
    frames: Dict[str, Frame]
    points: Dict[Tuple[str, str], dict]
    plates: Dict[str, dict]
    grid_scale: float = 1.0
    image_xz: Dict[Tuple[str, int, str], Tuple[float, float, float, float]] = field(
        default_factory=dict)

    def rows(self) -> List[dict]:
        """One dict per benchmark, keys :data:`TRUTH_COLUMNS`."""
        return [dict(id=bid, **{k: v[k] for k in TRUTH_COLUMNS if k != "id"})
                for bid, v in self.benchmarks.items()]

    def to_csv(self, path: Union[str, Path], decimals: int = 4) -> None:
        """Write :meth:`rows` as CSV (NaN written empty)."""
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(TRUTH_COLUMNS)
            for r in self.rows():
                w.writerow([_fmt(r[c], decimals) for c in TRUTH_COLUMNS])


# --------------------------------------------------------------------------
# Geometry primitives
# --------------------------------------------------------------------------
def rotation_error(eps: float, omega: float, kappa: float) -> np.ndarray:
    """``R_err = Rz(eps) @ Rx(omega) @ Ry(kappa)`` (right-handed, radians).

    Axes are the camera axes x (right), y (forward), z (up).  Positive eps
    turns the optical axis left, positive omega tilts it up, positive kappa
    lowers the camera's right side.
    """
    ce, se = math.cos(eps), math.sin(eps)
    co, so = math.cos(omega), math.sin(omega)
    ck, sk = math.cos(kappa), math.sin(kappa)
    rz = np.array([[ce, -se, 0.0], [se, ce, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, co, -so], [0.0, so, co]])
    ry = np.array([[ck, 0.0, sk], [0.0, 1.0, 0.0], [-sk, 0.0, ck]])
    return rz @ rx @ ry


def horizontal_axes(frm: Sequence[float], to: Sequence[float]) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(across, along, up) unit vectors for the horizontal direction frm -> to.

    ``along`` is horizontal from ``frm`` to ``to``; ``across`` is horizontal,
    to the right looking along ``along``: ``(along_N, -along_E, 0)``.
    """
    d = np.asarray(to, float)[:2] - np.asarray(frm, float)[:2]
    n = math.hypot(d[0], d[1])
    if n == 0.0:
        raise ValueError("station and target coincide in plan")
    along = np.array([d[0] / n, d[1] / n, 0.0])
    across = np.array([along[1], -along[0], 0.0])
    return across, along, np.array([0.0, 0.0, 1.0])


def camera_rotation(c: Sequence[float], o: Sequence[float],
                    angles: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Camera rotation ``R = R_ideal @ R_err``; columns = camera axes in ENU.

    ``R_ideal`` has a horizontal optical axis pointing at ``o`` from ``c``.
    """
    across, along, up = horizontal_axes(c, o)
    return np.column_stack([across, along, up]) @ rotation_error(*angles)


def project(p: Sequence[float], c: Sequence[float], r: np.ndarray, f: float) -> Tuple[float, float]:
    """Raw image coordinates (x, z) in mm of point p (collinearity)."""
    q = r.T @ (np.asarray(p, float) - np.asarray(c, float))
    if q[1] <= 0.0:
        raise ValueError("point behind the camera")
    return f * q[0] / q[1], f * q[2] / q[1]


def frame_to_map(azimuth_deg: float, dX: float, d_along: float, dZ: float) -> Tuple[float, float, float]:
    """Map components (dE, dN, dH) of a vector given in an alignment frame.

    ``azimuth_deg`` is the grid azimuth of ``along`` (clockwise from north).
    """
    a = math.radians(azimuth_deg)
    along = (math.sin(a), math.cos(a))
    across = (along[1], -along[0])
    return (dX * across[0] + d_along * along[0], dX * across[1] + d_along * along[1], dZ)


# --------------------------------------------------------------------------
# Output helpers
# --------------------------------------------------------------------------
def _fmt(v, decimals: Optional[int] = None) -> str:
    if v is None:
        return ""
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    v = float(v)
    if math.isnan(v):
        return ""
    if decimals is None:
        return repr(v)
    s = f"{round(v, decimals):.{decimals}f}"
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return s


def _toml_value(v) -> str:
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        s = repr(float(v))
        if not any(ch in s for ch in ".en"):
            s += ".0"
        return s
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def _write_csv(path: Path, header: List[str], rows: Iterable[Sequence[str]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            w.writerow(r)


# --------------------------------------------------------------------------
# The simulator
# --------------------------------------------------------------------------
GrossError = Tuple  # (alignment, plate, id, pass, d_px_mm, d_pz_mm[, pointing index])


def simulate(
    site: Site,
    out_dir: Union[str, Path],
    *,
    method: str = "rigorous",
    rng: Union[None, int, np.random.Generator] = None,
    pass_tolerance_mm: float = 0.015,
    n_pointings_per_pass: int = 1,
    pointing_sigma_mm: float = 0.0,
    gross_errors: Sequence[GrossError] = (),
    write_reference_xz: bool = True,
    reference_xz_sigma_mm: float = 0.0,
    geodetic_noise: bool = False,
    taping_noise: bool = False,
    round_mm: Optional[int] = None,
    survey_name: str = "survey.toml",
) -> Truth:
    """Simulate a survey, write it to ``out_dir`` and return the truth.

    Parameters
    ----------
    site : Site
        Site description and true shifts.
    out_dir : path
        Directory to write survey.toml, benchmarks.csv, geodetic.csv,
        taping.csv and parallaxes.csv to (created if missing).
    method : str
        Written to ``[options] method`` (``"rigorous"`` or ``"paper"``).
    rng : None, int or numpy Generator
        Source of all random draws; ``None`` means ``default_rng(0)``.
    pass_tolerance_mm : float
        Written to ``[options] pass_tolerance_mm``.
    n_pointings_per_pass : int
        Rows per pass (F, then B) for every point on every plate.
    pointing_sigma_mm : float
        Gaussian noise (1-sigma, mm) added independently to px and pz of every
        pointing row.
    gross_errors : sequence of tuples
        ``(alignment, plate, id, pass, d_px_mm, d_pz_mm[, k])`` added to the
        k-th pointing (default 0, the first) of that pass.
    write_reference_xz : bool
        Write x_mm, z_mm (else leave them empty).
    reference_xz_sigma_mm : float
        Gaussian noise (mm) added to the written x_mm, z_mm of every row.
    geodetic_noise, taping_noise : bool
        Add Gaussian noise with the benchmarks' m_plan_mm/m_H_mm resp.
        m_along_mm to geodetic.csv resp. taping.csv (ground mm; plan noise is
        scaled by k with the shift).
    round_mm : int or None
        Decimals of every millimetre value written; ``None``: full precision.
    survey_name : str
        File name of the TOML.

    Returns
    -------
    Truth
    """
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    k = float(site.grid_scale)
    f0 = float(site.focal_length_mm)
    ids = [b.id for b in site.benchmarks]
    if len(set(ids)) != len(ids):
        raise ValueError("benchmark ids are not unique")
    for s in site.shifts_mm:
        if s not in ids:
            raise KeyError(f"shift for unknown benchmark {s!r}")
    e0, n0 = site.origin_EN if site.origin_EN is not None else (site.benchmarks[0].E, site.benchmarks[0].N)

    pos0: Dict[str, np.ndarray] = {}
    pos1: Dict[str, np.ndarray] = {}
    shift: Dict[str, np.ndarray] = {}
    for b in site.benchmarks:
        p = np.array([(b.E - e0) / k, (b.N - n0) / k, b.H])
        s = np.asarray(site.shifts_mm.get(b.id, (0.0, 0.0, 0.0)), float)
        pos0[b.id], shift[b.id], pos1[b.id] = p, s, p + s / 1000.0

    # ---- roles -----------------------------------------------------------
    roles: Dict[str, str] = {}
    for a in site.alignments:
        for bid, role in [(a.target, "target"), (a.station, "station")]:
            roles[bid] = role
    for b in site.benchmarks:
        if b.alignment:
            roles[b.id] = "benchmark"
    for a in site.alignments:
        for c in a.controls:
            roles[c] = "control"

    frames: Dict[str, Frame] = {}
    points: Dict[Tuple[str, str], dict] = {}
    plates: Dict[str, dict] = {}
    par_rows: List[List[str]] = []
    bench_frame: Dict[str, Tuple[str, dict]] = {}
    image_xz: Dict[Tuple[str, int, str], Tuple[float, float, float, float]] = {}

    # ---- draws per alignment (orientation, offsets) ----------------------
    for a in site.alignments:
        n = int(a.n_plates)
        if a.orientation_rad is None:
            sig = np.broadcast_to(np.asarray(a.orientation_sigma_rad, float), (3,))
            ori = rng.normal(size=(2, n, 3)) * sig
        else:
            ori = np.array(a.orientation_rad, float).reshape(2, n, 3)
        if a.comparator_offset_mm is None:
            off = rng.uniform(-a.comparator_offset_max_mm, a.comparator_offset_max_mm, size=(n, 2))
        else:
            off = np.array(a.comparator_offset_mm, float).reshape(n, 2)
        plates[a.id] = dict(orientation_rad=ori, comparator_offset_mm=off)

    gross: Dict[Tuple[str, int, str, str, int], Tuple[float, float]] = {}
    for g in gross_errors:
        key = (str(g[0]), int(g[1]), str(g[2]), str(g[3]), int(g[6]) if len(g) > 6 else 0)
        dpx, dpz = gross.get(key, (0.0, 0.0))
        gross[key] = (dpx + float(g[4]), dpz + float(g[5]))
    used_gross = set()

    # ---- per alignment: frame, truth, plates -----------------------------
    for a in site.alignments:
        s0, o0 = pos0[a.station], pos0[a.target]
        s1, o1 = pos1[a.station], pos1[a.target]
        h0 = float(a.instrument_height_m)
        c0 = s0 + np.array([0.0, 0.0, h0])
        c1 = s1 + np.array([0.0, 0.0, h0 + a.instrument_height_change_mm / 1000.0])
        across, along, up = horizontal_axes(s0, o0)
        b_s = site.benchmark(a.station)
        frame = Frame(a.id, c0, (b_s.E, b_s.N, b_s.H + h0), across, along, up)
        frames[a.id] = frame

        photographed = [b.id for b in site.benchmarks if b.alignment == a.id]
        related = list(dict.fromkeys([a.station, a.target, *a.controls, *photographed]))
        pointed = list(dict.fromkeys([a.target, *a.controls, *photographed]))

        r0_ideal = camera_rotation(c0, o0)
        xo_ideal, zo_ideal = project(o0, c0, r0_ideal, f0)
        for bid in related:
            xyz = frame.coords(pos0[bid])
            d = frame.components(shift[bid])
            if bid == a.station:
                xr = zr = math.nan
            else:
                xi, zi = project(pos0[bid], c0, r0_ideal, f0)
                xr, zr = xi - xo_ideal, zi - zo_ideal
            local_role = ("station" if bid == a.station else "target" if bid == a.target
                          else "control" if bid in a.controls else "benchmark")
            rec = dict(profile=site.benchmark(bid).profile, alignment=a.id, role=local_role,
                       dX_mm=float(d[0]), d_along_mm=float(d[1]), dZ_mm=float(d[2]),
                       dE_mm=float(shift[bid][0]), dN_mm=float(shift[bid][1]), dH_mm=float(shift[bid][2]),
                       X_m=float(xyz[0]), Y_m=float(xyz[1]), Z_m=float(xyz[2]),
                       x_ref_mm=float(xr), z_ref_mm=float(zr))
            points[(a.id, bid)] = rec
            if site.benchmark(bid).alignment == a.id:
                bench_frame[bid] = (a.id, rec)

        ori = plates[a.id]["orientation_rad"]
        off = plates[a.id]["comparator_offset_mm"]
        f1 = f0 + a.focal_length_change_mm
        for kp in range(int(a.n_plates)):
            r0 = camera_rotation(c0, o0, ori[0, kp])
            r1 = camera_rotation(c1, o1, ori[1, kp])
            xo0, zo0 = project(o0, c0, r0, f0)
            for bid in pointed:
                x0, z0 = project(pos0[bid], c0, r0, f0)
                x1, z1 = project(pos1[bid], c1, r1, f1)
                image_xz[(a.id, kp + 1, bid)] = (x0, z0, x1, z1)
                px = (x1 + off[kp, 0]) - x0
                pz = (z1 + off[kp, 1]) - z0
                for pas in ("F", "B"):
                    for ip in range(int(n_pointings_per_pass)):
                        npx, npz = (rng.normal(size=2) * pointing_sigma_mm) if pointing_sigma_mm > 0 else (0.0, 0.0)
                        gkey = (a.id, kp + 1, bid, pas, ip)
                        gpx, gpz = gross.get(gkey, (0.0, 0.0))
                        if gkey in gross:
                            used_gross.add(gkey)
                        if write_reference_xz:
                            nx, nz = (rng.normal(size=2) * reference_xz_sigma_mm) if reference_xz_sigma_mm > 0 else (0.0, 0.0)
                            xs, zs = _fmt(x0 - xo0 + nx, round_mm), _fmt(z0 - zo0 + nz, round_mm)
                        else:
                            xs = zs = ""
                        par_rows.append([a.id, str(kp + 1), bid, pas, xs, zs,
                                         _fmt(px + npx + gpx, round_mm), _fmt(pz + npz + gpz, round_mm)])
    missing = set(gross) - used_gross
    if missing:
        raise ValueError(f"gross errors match no pointing: {sorted(missing)}")

    # ---- truth per benchmark ---------------------------------------------
    nan = math.nan
    bench_truth: Dict[str, dict] = {}
    for b in site.benchmarks:
        if b.id in bench_frame:
            rec = dict(bench_frame[b.id][1])
        else:
            rec = dict(profile=b.profile, alignment=b.alignment, role=roles.get(b.id, ""),
                       dX_mm=nan, d_along_mm=nan, dZ_mm=nan,
                       dE_mm=float(shift[b.id][0]), dN_mm=float(shift[b.id][1]),
                       dH_mm=float(shift[b.id][2]), X_m=nan, Y_m=nan, Z_m=nan, x_ref_mm=nan, z_ref_mm=nan)
        rec["alignment"] = b.alignment
        rec["role"] = roles.get(b.id, "")
        bench_truth[b.id] = rec

    # ---- geodetic.csv ------------------------------------------------------
    geo_ids = []
    for a in site.alignments:
        geo_ids += [a.station, a.target, *a.controls]
    geo_ids = [i for i in ids if i in set(geo_ids)]
    geo_rows = []
    for bid in geo_ids:
        b = site.benchmark(bid)
        s = shift[bid].copy()
        if geodetic_noise:
            s = s + rng.normal(size=3) * np.array([b.m_plan_mm, b.m_plan_mm, b.m_H_mm])
        geo_rows.append([bid, _fmt(k * s[0], round_mm), _fmt(k * s[1], round_mm), _fmt(s[2], round_mm),
                         _fmt(b.m_plan_mm, round_mm), _fmt(b.m_H_mm, round_mm)])

    # ---- taping.csv --------------------------------------------------------
    tap_rows = []
    for b in site.benchmarks:
        if not b.alignment:
            continue
        aid, rec = bench_frame[b.id]
        a = next(x for x in site.alignments if x.id == aid)
        dist = float(np.hypot(*(pos0[b.id] - pos0[a.station])[:2]))
        m = b.m_along_mm if b.m_along_mm is not None else dist / 10.0  # 1:10000, m -> mm
        d = rec["d_along_mm"] + (rng.normal() * m if taping_noise else 0.0)
        tap_rows.append([b.id, _fmt(d, round_mm), _fmt(m, round_mm)])

    # ---- benchmarks.csv ----------------------------------------------------
    bm_rows = [[b.id, b.profile, b.alignment, _fmt(b.E), _fmt(b.N), _fmt(b.H)] for b in site.benchmarks]

    _write_csv(out / "benchmarks.csv", BENCHMARK_COLUMNS, bm_rows)
    _write_csv(out / "geodetic.csv", GEODETIC_COLUMNS, geo_rows)
    _write_csv(out / "taping.csv", TAPING_COLUMNS, tap_rows)
    _write_csv(out / "parallaxes.csv", PARALLAX_COLUMNS, par_rows)
    (out / survey_name).write_text(
        _survey_toml(site, method=method, pass_tolerance_mm=pass_tolerance_mm), encoding="utf-8")

    return Truth(bench_truth, frames, points, plates, k, image_xz)


def _survey_toml(site: Site, *, method: str, pass_tolerance_mm: float) -> str:
    v = _toml_value
    lines = [
        'format = "profileshift/1"',
        f"name = {v(site.name)}",
        f"crs = {v(site.crs)}",
        "",
        "[epochs]",
        f"reference = {v(site.epochs[0])}",
        f"current = {v(site.epochs[1])}",
        "",
        "[camera]",
        f"focal_length_mm = {v(float(site.focal_length_mm))}",
    ]
    profiles = site.profiles
    if profiles is None:
        profiles = [Profile(p) for p in dict.fromkeys(b.profile for b in site.benchmarks)]
    for p in profiles:
        lines += ["", "[[profile]]", f"id = {v(p.id)}"]
        if p.common_line is not None:
            lines.append(f"common_line = {v(list(p.common_line))}")
    for a in site.alignments:
        fdecl = a.focal_length_change_mm if a.focal_length_change_declared_mm is None else a.focal_length_change_declared_mm
        lines += [
            "", "[[alignment]]",
            f"id = {v(a.id)}",
            f"profile = {v(a.profile)}",
            f"station = {v(a.station)}",
            f"target = {v(a.target)}",
            f"controls = {v(list(a.controls))}",
            f"instrument_height_m = {v(float(a.instrument_height_m))}",
            f"instrument_height_change_mm = {v(float(a.instrument_height_change_mm))}",
            f"focal_length_change_mm = {v(float(fdecl))}",
        ]
    lines += [
        "", "[tables]",
        'benchmarks = "benchmarks.csv"',
        'geodetic = "geodetic.csv"',
        'taping = "taping.csv"',
        'parallaxes = "parallaxes.csv"',
        "", "[options]",
        f"pass_tolerance_mm = {v(float(pass_tolerance_mm))}",
        f"method = {v(method)}",
        "",
    ]
    return "\n".join(lines)


# --------------------------------------------------------------------------
# Site builders for tests
# --------------------------------------------------------------------------
def straight_site(
    *,
    target_distance_m: float = 150.0,
    benchmark_distances_m: Sequence[float] = (20.0, 60.0, 100.0),
    offsets_m: Optional[Sequence[float]] = None,
    heights_m: Optional[Sequence[float]] = None,
    slope: float = 0.0,
    target_height_m: Optional[float] = None,
    instrument_height_m: float = 1.5,
    instrument_height_change_mm: float = 0.0,
    focal_length_change_mm: float = 0.0,
    azimuth_deg: float = 30.0,
    station_EN: Tuple[float, float] = (350000.0, 5420000.0),
    station_H: float = 500.0,
    shifts_mm: Optional[Mapping[str, Sequence[float]]] = None,
    frame_shifts_mm: Optional[Mapping[str, Sequence[float]]] = None,
    controls: Sequence[str] = ("B1",),
    n_plates: int = 8,
    orientation_rad: Optional[np.ndarray] = None,
    orientation_sigma_rad: Union[float, Sequence[float]] = 0.0,
    comparator_offset_mm: Optional[np.ndarray] = None,
    comparator_offset_max_mm: float = 2.0,
    grid_scale: float = 1.0,
    focal_length_mm: float = 190.0,
) -> Site:
    """A single straight alignment: station ``S``, target ``O``, benchmarks B1..Bn.

    Parameters
    ----------
    target_distance_m : float
        Horizontal ground distance S-O, m.
    benchmark_distances_m : sequence of float
        Along-line ground distances of B1..Bn from S, m.
    offsets_m : sequence of float or None
        Across offsets (right positive) of B1..Bn, m; default 0.
    heights_m : sequence of float or None
        Heights of B1..Bn relative to the slope line ``station_H + slope*d``, m.
    slope : float
        Height gradient along the line (dH/d, negative downhill).
    target_height_m : float or None
        Height of O; default ``station_H + slope*target_distance_m``.
    azimuth_deg : float
        Grid azimuth of the line S -> O.
    shifts_mm : mapping id -> (dE, dN, dH), ground mm, map frame.
    frame_shifts_mm : mapping id -> (dX, d_along, dZ), ground mm in the
        alignment frame; added to ``shifts_mm``.
    controls : ids of the controls (default the nearest benchmark ``B1``).
    Other parameters go to :class:`AlignmentSpec` / :class:`Site`.
    """
    n = len(benchmark_distances_m)
    offsets_m = [0.0] * n if offsets_m is None else list(offsets_m)
    heights_m = [0.0] * n if heights_m is None else list(heights_m)
    a = math.radians(azimuth_deg)
    al = np.array([math.sin(a), math.cos(a)])
    ac = np.array([al[1], -al[0]])
    e_s, n_s = station_EN

    def place(d, x):
        g = d * al + x * ac
        return e_s + grid_scale * g[0], n_s + grid_scale * g[1]

    bms = [Benchmark("S", "P1", e_s, n_s, station_H)]
    eo, no = place(target_distance_m, 0.0)
    ho = station_H + slope * target_distance_m if target_height_m is None else target_height_m
    bms.append(Benchmark("O", "P1", eo, no, ho))
    for i, (d, x, h) in enumerate(zip(benchmark_distances_m, offsets_m, heights_m)):
        e, nn = place(d, x)
        bms.append(Benchmark(f"B{i + 1}", "P1", e, nn, station_H + slope * d + h, alignment="A1"))
    shifts: Dict[str, np.ndarray] = {}
    for bid, s in (shifts_mm or {}).items():
        shifts[bid] = shifts.get(bid, np.zeros(3)) + np.asarray(s, float)
    for bid, s in (frame_shifts_mm or {}).items():
        shifts[bid] = shifts.get(bid, np.zeros(3)) + np.asarray(frame_to_map(azimuth_deg, *s), float)
    al_spec = AlignmentSpec(
        "A1", "P1", "S", "O", tuple(controls),
        instrument_height_m=instrument_height_m,
        instrument_height_change_mm=instrument_height_change_mm,
        focal_length_change_mm=focal_length_change_mm,
        n_plates=n_plates, orientation_rad=orientation_rad,
        orientation_sigma_rad=orientation_sigma_rad,
        comparator_offset_mm=comparator_offset_mm,
        comparator_offset_max_mm=comparator_offset_max_mm)
    return Site(bms, [al_spec], {k_: tuple(v) for k_, v in shifts.items()},
                profiles=[Profile("P1", ("S", "O"))], grid_scale=grid_scale,
                focal_length_mm=focal_length_mm, origin_EN=(e_s, n_s))


def random_site(
    rng: np.random.Generator,
    *,
    n_benchmarks: int = 4,
    distance_range_m: Tuple[float, float] = (50.0, 300.0),
    max_shift_mm: float = 300.0,
    max_base_shift_mm: float = 50.0,
    max_slope: float = 0.1,
    orientation_sigma_rad: float = 0.0,
    **kwargs,
) -> Site:
    """A random single-alignment site for property tests.

    Target distance uniform in ``distance_range_m``; benchmarks at distances
    uniform in [10 m, 0.95 D] sorted, across offsets up to 0.15 of their
    distance (max 5 m), heights within +-1 m of a slope line of gradient up to
    ``max_slope``; benchmark shifts uniform up to ``max_shift_mm`` per
    component, shifts of S, O and the control (B1, the nearest) up to
    ``max_base_shift_mm``.  Extra keyword arguments go to :func:`straight_site`.
    """
    D = float(rng.uniform(*distance_range_m))
    d = np.sort(rng.uniform(10.0, 0.95 * D, size=n_benchmarks))
    x = rng.uniform(-1.0, 1.0, size=n_benchmarks) * np.minimum(0.15 * d, 5.0)
    h = rng.uniform(-1.0, 1.0, size=n_benchmarks)
    slope = float(rng.uniform(-max_slope, max_slope))
    az = float(rng.uniform(0.0, 360.0))
    shifts = {f"B{i + 1}": tuple(rng.uniform(-max_shift_mm, max_shift_mm, 3)) for i in range(n_benchmarks)}
    for bid in ("S", "O", "B1"):
        shifts[bid] = tuple(rng.uniform(-max_base_shift_mm, max_base_shift_mm, 3))
    kwargs.setdefault("instrument_height_m", float(rng.uniform(1.3, 1.7)))
    kwargs.setdefault("instrument_height_change_mm", float(rng.uniform(-200.0, 200.0)))
    return straight_site(target_distance_m=D, benchmark_distances_m=list(d), offsets_m=list(x),
                         heights_m=list(h), slope=slope, azimuth_deg=az, shifts_mm=shifts,
                         orientation_sigma_rad=orientation_sigma_rad, **kwargs)
