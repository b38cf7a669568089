"""One entry to the reduction: the method chosen, then the significance of the shifts.

This is the only module that knows every method, so the methods never import
one another:

* ``rigorous`` and ``paper``: :func:`.reduction.reduce_photogrammetric`;
* ``adjusted``: :func:`.adjustment.reduce_adjusted`;
* a survey without alignments (geodetic only): :func:`.results.geodetic_only_results`.
"""

from .adjustment import reduce_adjusted
from .reduction import reduce_photogrammetric
from .results import geodetic_only_results
from .shift_significance import add_significance
from ..input.errors import SurveyError
from ..input.model import METHODS

__all__ = ["reduce_survey", "METHODS"]


def reduce_survey(survey, method=None, grid_scale=1.0, progress=None, alpha=0.05,
                  significance=True):
    """Reduce a survey to benchmark displacements, with their significance.

    Parameters
    ----------
    survey : Survey
    method : {"rigorous", "paper", "adjusted"}, optional
        Default: the survey's ``[options] method``.
    grid_scale : float or array_like (per alignment)
        Combined grid factor k of the CRS at the site (point scale times the
        height factor); ground = grid / k.
    progress : callable, optional
        Called with a fraction 0..1 as the work advances.
    alpha : float
        Level of the significance test of every shift (and of the adjusted
        method's global test).
    significance : bool
        Add the columns of :func:`.shift_significance.add_significance` (test of
        each shift against its covariance at level ``alpha``, minimal detectable
        displacement, 95 % ellipse).

    Returns
    -------
    Results

    Raises
    ------
    SurveyError
        An unknown method, or input that only the reduction can judge.
    """
    if survey.options.get("images") is not None:
        raise SurveyError("the survey's plates are images that are not measured yet: measure "
                          "them first ('profileshift measure', or 'profileshift run', which "
                          "measures, then reduces)", survey.table_names.get("parallaxes"))
    method = method or survey.method
    if method not in METHODS:
        raise SurveyError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not survey.alignments:
        res = geodetic_only_results(survey, grid_scale)
    elif method == "adjusted":
        res = reduce_adjusted(survey, grid_scale=grid_scale, progress=progress, alpha=alpha)
    else:
        res = reduce_photogrammetric(survey, method, grid_scale, progress)
    if not significance:
        return res
    return add_significance(res, alpha=alpha)
