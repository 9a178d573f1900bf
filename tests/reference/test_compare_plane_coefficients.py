"""A plane submitted as implicit coefficients [a, b, c, d] (a·x + b·y + c·z + d = 0), as open3d and pyransac3d give it."""
from __future__ import annotations

import itertools
import json
from decimal import Decimal, localcontext

import flint
import pytest

from reference.compare import compare_dataset
from reference.compare.submission import parse_submission
from reference.datasets.dataset_file import DATASETS_DIR
from reference.errors import InputError

DATASET = json.loads((DATASETS_DIR / "open" / "plane-average-001.json").read_text())


def _coefficients(ref, digits=40):
    """[a, b, c, d] of the reference plane: the normal as published, d = −n·p exactly, all as strings."""
    n = [Decimal(x) for x in ref["parameters"]["normal"]]
    p = [Decimal(x) for x in ref["parameters"]["point"]]
    with localcontext() as ctx:
        ctx.prec = 200
        d = -sum(a * b for a, b in zip(n, p))
    return [str(x) for x in n] + [str(d)]


def _q(x):
    return flint.fmpq(*Decimal(x).as_integer_ratio())


def test_the_point_box_holds_the_foot_of_the_origin_for_every_corner_of_the_coefficient_box():
    coef = ["0.3", "-1.25", "2.0", "-7.5"]         # strings: each known to half a unit in its last place
    parsed = parse_submission("plane", {"parameters": {"coefficients": coef}})
    assert parsed.names == ("point", "normal")
    assert parsed.values["normal"] == [Decimal("0.3"), Decimal("-1.25"), Decimal("2.0")]
    half = [Decimal("0.05"), Decimal("0.005"), Decimal("0.05"), Decimal("0.05")]
    assert parsed.halfwidths["normal"] == half[:3]
    corners = itertools.product(*[(_q(c) - _q(h), _q(c) + _q(h)) for c, h in zip(coef, half)])
    widest = [flint.fmpq(0)] * 3
    for a, b, c, d in corners:
        s = a * a + b * b + c * c
        foot = [-d * x / s for x in (a, b, c)]
        for i, f in enumerate(foot):
            off = abs(f - _q(parsed.values["point"][i]))
            assert off <= _q(parsed.halfwidths["point"][i]), (i, float(off), parsed.halfwidths["point"][i])
            widest[i] = max(widest[i], off)
    # and not absurdly wider than the corners' own spread (an interval enclosure of a rational map)
    for i in range(3):
        assert _q(parsed.halfwidths["point"][i]) <= 4 * widest[i]


def test_the_reference_as_coefficients_scores_like_the_reference_as_point_and_normal():
    ref = DATASET["reference"]
    coef = _coefficients(ref)
    by_coef = compare_dataset(DATASET, {"feature": "plane", "parameters": {"coefficients": coef}})
    direct = compare_dataset(DATASET, {"feature": "plane", "parameters": ref["parameters"]})
    for name in ("separation", "tilt"):
        a, b = by_coef.measures[name], direct.measures[name]
        # the same plane up to d's rounding to 200 digits: both measures vanish within their bounds
        assert abs(a.value) <= a.bound and abs(b.value) <= b.bound
        assert a.bound < 1e-25
    assert abs(by_coef.objective_excess) < 1e-40


def test_float64_coefficients_of_the_reference_conform_at_a_tight_mpe():
    ref = DATASET["reference"]
    a, b, c, d = (float(x) for x in _coefficients(ref))
    sub = json.loads(json.dumps({"feature": "plane", "parameters": {"coefficients": [a, b, c, d]}}))
    scale = 300.0                                   # the dataset's points lie within ~300 mm of the origin
    res = compare_dataset(DATASET, sub, mpe_length=1e-9 * scale, mpe_angle=1e-9)
    assert res.verdict == "conformance", {k: (m.value, m.bound) for k, m in res.measures.items()}


@pytest.mark.parametrize("params, sentence", [
    ({"coefficients": [1, 2, 3]}, "'coefficients' of a plane in the result must be a list of 4 numbers"),
    ({"coefficients": [0, 0, 0, 5]}, "the coefficients a, b, c of the plane in the result are all zero"),
    ({"coefficients": [1, 0, 0, 1], "normal": [1, 0, 0]}, "mixes representations of a plane"),
])
def test_bad_coefficients_are_one_sentence(params, sentence):
    with pytest.raises(InputError, match=sentence.replace("(", r"\(").replace(")", r"\)")):
        parse_submission("plane", {"parameters": params})
