"""``profileshift stereo``: a stereopair measurement table -> OUTDIR/stereopair.csv.

Registered by :mod:`.main` through :func:`add_command`.  The numbers come from
:func:`..method.stereo.stereopair_results` (Blyumin's stereopair coordinates, see
docs/stereopair.md).  Bad input prints one line and exits 2 (the caller's
handler); nothing is written then.  The output is written atomically.
"""

import argparse
import math
import os

__all__ = ["add_command", "run_stereo", "stereo_csv_text", "OUTPUT_NAME"]

OUTPUT_NAME = "stereopair.csv"

#: decimals of the float columns of stereopair.csv (metres: 1 micrometre)
DECIMALS = 6


def _fill(*paragraphs):
    import textwrap
    return "\n\n".join(textwrap.fill(p, 79) for p in paragraphs)


def add_command(sub):
    """Register ``profileshift stereo`` (its arguments and :func:`run_stereo`)."""
    from ..method.stereo_defaults import DEFAULT_PRECISIONS as D
    s = sub.add_parser(
        "stereo", help="coordinates of points from a stereopair measurement table (Blyumin)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=_fill("Space intersection of a stereopair (after M. A. Blyumin; "
                    "docs/stereopair.md): coordinates X, Y, Z in the base frame (origin at "
                    "the left projection centre, X along the base toward the right station, "
                    "Y forward, Z up), their a-priori standard errors and, with the left "
                    "station's position and the base azimuth, map coordinates E, N, H.  "
                    "Writes OUTDIR/stereopair.csv (id, X_m, Y_m, Z_m, m_X_m, m_Y_m, m_Z_m, "
                    "gap_m = shortest distance between the two rays, and E_m, N_m, H_m "
                    "with the station)."),
        epilog=_fill("TABLE.csv: UTF-8, comma separated, header row; columns id, x1_mm, z1_mm, "
               "x2_mm, z2_mm (image coordinates on the left and right frames, x right, z up, "
               "mm, as on a positive print), optionally p_mm = x1 - x2 (x2_mm may then be "
               "empty).", "Default precisions (from the seeds): base taped to 1 : 10 000 (m_B = B/10000), "
               f"f known to {D['m_f']} mm, image coordinates measured to {D['m_x']} mm; the "
               "x-parallax is not measured on its own unless --m-p is given (a "
               "stereocomparator such as the Zeiss Stecometer measures it to about "
               "0.002 mm: --m-p 0.002); rolls and the corrections Fx, Fz are taken as exact "
               "unless --m-alpha, --m-Fx, --m-Fz are given."))
    _add_pair_arguments(s)
    _add_georeferencing_arguments(s)
    _add_orientation_arguments(s)
    _add_precision_arguments(s, D)
    s.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                   help="output folder (created if missing)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing stereopair.csv")
    s.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    s.set_defaults(handler=run_stereo)


def _add_pair_arguments(s):
    """The table, the base, the principal distances, the intersection method."""
    s.add_argument("table", metavar="TABLE.csv", help="the measurement table")
    s.add_argument("--base-m", type=float, required=True, metavar="B",
                   help="base B between the projection centres, m (horizontal)")
    s.add_argument("--focal-mm", type=float, required=True, metavar="F",
                   help="principal distance f of the left camera, mm")
    s.add_argument("--focal2-mm", type=float, metavar="F2",
                   help="principal distance of the right camera, mm (default: F)")
    s.add_argument("--method", choices=["midpoint", "left"], default="midpoint",
                   help="midpoint: least-squares point of the two rays (default); left: "
                        "Blyumin's N-form (the point on the left ray)")
    s.add_argument("--p-tolerance-mm", type=float, default=0.001, metavar="MM",
                   help="allowed |x1 - x2 - p| where both x2_mm and p_mm are given "
                        "(default 0.001 mm)")


def _add_georeferencing_arguments(s):
    """The left station, the base azimuth, the instrument height, the grid factor."""
    g = s.add_argument_group("georeferencing (all of --station-E, --station-N, --station-H "
                             "and --base-azimuth-deg, or none)")
    g.add_argument("--station-E", type=float, metavar="E", help="left station mark, E, m")
    g.add_argument("--station-N", type=float, metavar="N", help="left station mark, N, m")
    g.add_argument("--station-H", type=float, metavar="H", help="left station mark, height, m")
    g.add_argument("--base-azimuth-deg", type=float, metavar="A",
                   help="grid azimuth of the base, left station toward right, degrees "
                        "clockwise from grid north")
    g.add_argument("--instrument-height-m", type=float, default=0.0, metavar="h",
                   help="height of the left projection centre above the mark, m (default 0)")
    g.add_argument("--crs", metavar="EPSG:xxxx",
                   help="projected CRS (metres) of the station: the combined grid scale "
                        "and height factor at the station scales the horizontal offsets "
                        "(default: none, factor 1)")
    g.add_argument("--grid-scale", type=float, metavar="K",
                   help="combined grid factor to use instead of the CRS's (grid = K * ground)")


def _add_orientation_arguments(s):
    """Rolls, corrections Fx, Fz, convergence and the principal-point parts."""
    o = s.add_argument_group("orientation (angles in degrees, corrections in mm; default 0)")
    for name, text in (("alpha1", "roll of the left frame, degrees, counter-clockwise on the "
                                  "positive print"),
                       ("alpha2", "roll of the right frame, degrees"),
                       ("Fx1", "correction Fx = x0 + f*yaw of the left frame, mm (yaw: axis "
                               "turned to the left)"),
                       ("Fz1", "correction Fz = z0 + f*tilt of the left frame, mm (tilt: "
                               "axis down)"),
                       ("Fx2", "correction Fx of the right frame, mm"),
                       ("Fz2", "correction Fz of the right frame, mm"),
                       ("convergence", "inward turn of each optical axis, degrees")):
        o.add_argument(f"--{name}", type=float, default=0.0, metavar="V", help=text)
    for name, text in (("x01", "left"), ("z01", "left"), ("x02", "right"), ("z02", "right")):
        o.add_argument(f"--{name}", type=float, default=0.0, metavar="MM",
                       help=f"principal-point part of F{name[0]}{name[-1]} ({text} frame, "
                            "measured system), mm (default 0: F due to the angles)")


def _add_precision_arguments(s, D):
    """The a-priori standard errors (defaults ``D``, :data:`DEFAULT_PRECISIONS`)."""
    m = s.add_argument_group("a-priori standard errors")
    m.add_argument("--m-B", type=float, metavar="M",
                   help="base, m (default B / 10 000: taping 1 : 10 000)")
    m.add_argument("--m-f", type=float, default=D["m_f"], metavar="MM",
                   help=f"each principal distance, mm (default {D['m_f']})")
    m.add_argument("--m-x", type=float, default=D["m_x"], metavar="MM",
                   help=f"image x (x1, and x2 without --m-p), mm (default {D['m_x']})")
    m.add_argument("--m-z", type=float, default=D["m_z"], metavar="MM",
                   help=f"image z (each frame), mm (default {D['m_z']})")
    m.add_argument("--m-p", type=float, metavar="MM",
                   help="measured x-parallax, mm: x2 = x1 - p (default: none, x2 measured "
                        "with --m-x; Stecometer about 0.002)")
    m.add_argument("--m-alpha", type=float, default=0.0, metavar="DEG",
                   help="each roll, degrees (default 0)")
    m.add_argument("--m-Fx", type=float, default=0.0, metavar="MM",
                   help="each Fx, mm (default 0)")
    m.add_argument("--m-Fz", type=float, default=0.0, metavar="MM",
                   help="each Fz, mm (default 0)")


def _station(args):
    from ..input.errors import SurveyError
    keys = ("station_E", "station_N", "station_H", "base_azimuth_deg")
    given = [getattr(args, k) is not None for k in keys]
    if not any(given):
        if args.crs:
            raise SurveyError("--crs needs the station (--station-E, --station-N, "
                              "--station-H, --base-azimuth-deg)")
        return None
    if not all(given):
        missing = ", ".join("--" + k.replace("_", "-")
                            for k, g in zip(keys, given) if not g)
        raise SurveyError(f"georeferencing needs the station and the base azimuth; missing "
                          f"{missing}")
    return args.station_E, args.station_N, args.station_H


def _grid_scale(args, station):
    from ..input.errors import SurveyError
    if args.grid_scale is not None:
        if not (math.isfinite(args.grid_scale) and args.grid_scale > 0):
            raise SurveyError(f"--grid-scale must be a number > 0, got {args.grid_scale!r}")
        return args.grid_scale
    if not args.crs or station is None:
        return 1.0
    from ..input.crs import check_survey_crs, site_factors
    check_survey_crs(args.crs, [station[0]], [station[1]], ("--crs", None, None))
    return float(site_factors(args.crs, [station[0]], [station[1]], [station[2]])
                 ["combined"][0])


def stereo_csv_text(columns, decimals=DECIMALS):
    """CSV text of :func:`..method.stereo.stereopair_results` columns, written as results.csv
    is (:func:`..method.table_text.csv_text`): floats to ``decimals``, empty where not
    finite."""
    import numpy as np
    from ..method.table_text import csv_text
    return csv_text(list(columns), [np.asarray(v) for v in columns.values()], decimals)


#: The longest base accepted, m (beyond it the value can only be a typing error: a base
#: of 1e300 m overflowed the intersection).
MAX_BASE_M = 1e5


def _check_numbers(args):
    """SurveyError naming the first option that is not > 0 (base, focal lengths,
    tolerance), not >= 0 (precisions) or not finite (orientation, height)."""
    from ..input.errors import SurveyError
    for k in ("base_m", "focal_mm", "focal2_mm", "p_tolerance_mm"):
        v = getattr(args, k)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise SurveyError(f"--{k.replace('_', '-')} must be a number > 0, got {v!r}")
    from ..input.survey import FOCAL_LENGTH_MM
    for k, (lo, hi), unit in (("base_m", (0.0, MAX_BASE_M), "m"),
                              ("focal_mm", FOCAL_LENGTH_MM, "mm"),
                              ("focal2_mm", FOCAL_LENGTH_MM, "mm")):
        v = getattr(args, k)
        if v is not None and not lo <= v <= hi:
            raise SurveyError(f"--{k.replace('_', '-')} must be {lo:g} to {hi:g} {unit}, "
                              f"got {v!r}")
    for k in ("m_B", "m_f", "m_x", "m_z", "m_p", "m_alpha", "m_Fx", "m_Fz"):
        v = getattr(args, k)
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise SurveyError(f"--{k.replace('_', '-')} must be a number >= 0, got {v!r}")
    for k in ("alpha1", "alpha2", "Fx1", "Fz1", "Fx2", "Fz2", "convergence",
              "x01", "z01", "x02", "z02", "instrument_height_m"):
        v = getattr(args, k)
        if not math.isfinite(v):
            raise SurveyError(f"--{k.replace('_', '-')} must be a finite number, got {v!r}")


def run_stereo(args):
    """``profileshift stereo``: check the options, read the table, compute, write
    OUTDIR/stereopair.csv atomically; returns the exit status 0."""
    from ..outputs.atomic import prepare_outdir, write_atomic
    from ..input.stereopair import read_stereopair_table
    from ..method.stereo import stereopair_results
    station = _station(args)
    _check_numbers(args)
    k = _grid_scale(args, station)
    table = read_stereopair_table(
        args.table, base_m=args.base_m, f1_mm=args.focal_mm, f2_mm=args.focal2_mm,
        p_tolerance_mm=args.p_tolerance_mm, alpha1=math.radians(args.alpha1),
        alpha2=math.radians(args.alpha2), Fx1=args.Fx1, Fz1=args.Fz1, Fx2=args.Fx2,
        Fz2=args.Fz2, convergence=math.radians(args.convergence), x01_mm=args.x01,
        z01_mm=args.z01, x02_mm=args.x02, z02_mm=args.z02, method=args.method)
    cols = stereopair_results(
        table, m_B=args.m_B, m_f=args.m_f, m_x=args.m_x, m_z=args.m_z, m_p=args.m_p,
        m_alpha=math.radians(args.m_alpha), m_Fx=args.m_Fx, m_Fz=args.m_Fz,
        station=station, base_azimuth_deg=args.base_azimuth_deg,
        instrument_height_m=args.instrument_height_m, grid_scale=k)
    out = os.path.join(args.output, OUTPUT_NAME)
    prepare_outdir(args.output, [OUTPUT_NAME], args.overwrite, [os.path.abspath(args.table)])
    write_atomic(out, stereo_csv_text(cols))
    if not args.quiet:
        print(f"{args.table}: {len(cols['id'])} points, method {args.method}"
              + (f", grid factor {k:.8f}" if station is not None else ""))
        print(f"wrote {out}")
    return 0
