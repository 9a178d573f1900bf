"""Scoring a submitted fit against the certified reference (docs/conventions.md, "Comparison measures").

* :mod:`.submission` — reading submissions (and references) into exact decimals
  with their quantization boxes, in any accepted representation;
* :mod:`.measures` — separation, tilt, radius, minor-radius and apex-angle
  differences and the objective, written once for mpmath and ``mpmath.iv``;
* :mod:`.uncertainty` — guaranteed bounds, standard uncertainty, ISO 14253-1
  verdicts;
* :mod:`.core` — :func:`compare` and :func:`compare_dataset`;
* :mod:`.points` — :func:`prepare`: a dataset's points read once for many
  comparisons;
* :mod:`.screen` and :mod:`.fast` — the float64 screen of the points for the
  separations' maxima and the double-double objective, both with rigorous
  error bounds;
* :mod:`.taylor`, :mod:`.quadratic`, :mod:`.difference` — the objective
  excess without cancellation: from moments at the reference with a Taylor
  remainder (spheres, 2D circles), exactly from second moments (planes,
  lines), and from per-point distance differences written in the parameters'
  differences (the other features);
* :mod:`.noise` — the deviations beside the uncertainty propagated from the
  data's noise, through :mod:`.propagate` (sigma points and Monte Carlo) for
  the measures without a closed form;
* :mod:`.enclose` — the mean-value enclosure of a direction's unit vector over
  its quantization box (tight bounds for boxes with one long axis);
* :mod:`.explain` — the dominant source of each measure's uncertainty and why
  an undecided verdict is undecided;
* :mod:`.assess` — a numerical error or a different answer, from the relative
  objective excess.
"""
from .core import COVERAGE_FACTOR, Comparison, Measure, compare, compare_dataset
from .measures import MEASURES
from .points import PreparedPoints, prepare
from .submission import parse_submission
from .uncertainty import CONFORMANCE, NON_CONFORMANCE, UNDECIDED

__all__ = ["compare", "compare_dataset", "Comparison", "Measure", "MEASURES", "COVERAGE_FACTOR",
           "parse_submission", "prepare", "PreparedPoints", "CONFORMANCE", "NON_CONFORMANCE", "UNDECIDED"]
