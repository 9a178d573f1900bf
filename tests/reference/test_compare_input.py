"""Malformed submissions and references are rejected with one clear sentence each (issue 4, item 2)."""
from __future__ import annotations

import pytest

from reference.compare import compare
from reference.errors import InputError

REF = {"parameters": {"point": ["0", "0", "0"], "direction": ["0", "0", "1"], "radius": "5",
                      "apex_angle_deg": "30"},
       "bounds": {"point": ["1e-30"] * 3, "direction": ["1e-30"] * 3, "radius": "1e-30", "apex_angle_deg": "1e-30"}}
PTS = [["5", "0", "0"], ["0", "5", "1"], ["-5", "0", "2"]]
GOOD = {"point": [0, 0, 0], "direction": [0, 0, 1], "radius": 5, "apex_angle_deg": 30}


def _sub(**changes):
    p = dict(GOOD)
    for k, v in changes.items():
        if v is None:
            p.pop(k)
        else:
            p[k] = v
    return {"feature": "cone", "parameters": p}


@pytest.mark.parametrize("submission, message", [
    (_sub(direction=[0, 0, 0]), "'direction' of a cone in the result has zero length"),
    (_sub(direction=["0", "0.0", "-0"]), "'direction' of a cone in the result has zero length"),
    (_sub(radius=-1.5), "'radius' of a cone in the result must not be negative, got -1.5"),
    (_sub(radius=float("nan")), "'radius' in the result must be finite, got nan"),
    (_sub(radius="Infinity"), "'radius' in the result must be finite, got 'Infinity'"),
    (_sub(point=[0, float("inf"), 0]), "coordinate 2 of 'point' in the result must be finite, got inf"),
    (_sub(point=[0, 0]), "'point' of a cone in the result needs 3 coordinates, got 2"),
    (_sub(point=5), "'point' of a cone in the result must be a list of 3 coordinates"),
    (_sub(radius=[5]), "'radius' of a cone in the result must be a single number"),
    (_sub(radius="five"), "'radius' in the result must be a number, got 'five'"),
    (_sub(apex_angle_deg=None), "the result is missing the parameter 'apex_angle_deg' of a cone"),
    (_sub(colour="red"), "unknown parameter 'colour' for a cone in the result; expected (point, direction, radius, "
                         "apex_angle_deg) or (point, direction, distance, apex_angle_deg) or (apex, direction, "
                         "apex_angle_deg)"),
    (_sub(apex=[0, 0, 0]), "the result mixes representations of a cone: 'apex' does not go with 'point', "
                           "'direction', 'radius', 'apex_angle_deg'; give (point, direction, radius, apex_angle_deg) "
                           "or (point, direction, distance, apex_angle_deg) or (apex, direction, apex_angle_deg)"),
    (_sub(apex_angle_deg=180), "'apex_angle_deg' of a cone in the result must lie strictly between 0 and 180 "
                               "degrees, got 180"),
    ({"feature": "cylinder", "parameters": GOOD}, "the result is for a cylinder, but the dataset holds a cone"),
    ({"feature": "ellipse", "parameters": GOOD}, "the result is for an ellipse, but the dataset holds a cone"),
    ({"feature": "cone"}, "the result has no 'parameters' object"),
    ([1, 2], "the result must be a JSON object with 'feature' and 'parameters'"),
    ({"feature": "cone", "parameters": GOOD, "convention": "nist"},
     "unknown convention 'nist'; known conventions: fitref, tracim"),
    ({"feature": "cone", "parameters": [1, 2]}, "the parameters of the result must be an object of named values"),
])
def test_bad_submission_is_rejected_with_one_sentence(submission, message):
    with pytest.raises(InputError) as err:
        compare("cone", REF, submission, PTS)
    assert str(err.value) == message


def test_diameter_and_radius_together_are_rejected():
    sub = {"feature": "sphere", "parameters": {"center": [0, 0, 0], "radius": 1, "diameter": 2}}
    ref = {"parameters": {"center": ["0", "0", "0"], "radius": "1"}, "bounds": {"center": ["0"] * 3, "radius": "0"}}
    with pytest.raises(InputError, match=r"^the result mixes representations of a sphere: 'diameter' does not go "
                                         r"with 'center', 'radius'; give \(center, radius\) or \(center, diameter\)$"):
        compare("sphere", ref, sub, PTS + [["0", "0", "5"]])


@pytest.mark.parametrize("reference, message", [
    ({"parameters": REF["parameters"]}, "the reference carries no certified bounds, so no guaranteed comparison "
                                        "is possible"),
    ({"parameters": REF["parameters"], "bounds": {}}, "the reference carries no certified bounds, so no guaranteed "
                                                      "comparison is possible"),
    ({"parameters": {"apex": ["0", "0", "0"], "direction": ["0", "0", "1"], "apex_angle_deg": "30"}, "bounds": {}},
     "the reference parameters of a cone must be exactly point, direction, radius, apex_angle_deg"),
    ({"parameters": REF["parameters"], "bounds": dict(REF["bounds"], radius="-1")},
     "the bound of 'radius' in the reference must not be negative"),
    ({"parameters": REF["parameters"], "bounds": dict(REF["bounds"], point=["0"])},
     "the bound of 'point' in the reference must have 3 entries"),
    ({"bounds": {}}, "the reference must be an object with 'parameters' and 'bounds'"),
])
def test_bad_reference_is_rejected_with_one_sentence(reference, message):
    with pytest.raises(InputError) as err:
        compare("cone", reference, _sub(), PTS)
    assert str(err.value) == message


@pytest.mark.parametrize("kwargs, message", [
    ({"mpe_length": 0}, "the length MPE must be positive, got 0"),
    ({"mpe_angle": "-0.1"}, "the angle MPE must be positive, got -0.1"),
    ({"mpe_angle": "abc"}, "the angle MPE must be a number, got 'abc'"),
    ({"criterion": "projected"}, "the criterion 'projected' is not available for comparing a cone"),
    ({"criterion": "directional"}, "the criterion 'directional' is not available for comparing a cone"),
    ({"coordinates": "polar"}, "the coordinates 'polar' are not available for comparing a cone"),
    ({"coordinates": "spherical"}, "the coordinates 'spherical' are not available for comparing a cone"),
    ({"coverage_factor": 0}, "the coverage factor must be a positive integer, got 0"),
])
def test_bad_options_are_rejected_with_one_sentence(kwargs, message):
    with pytest.raises(InputError) as err:
        compare("cone", REF, _sub(), PTS, **kwargs)
    assert str(err.value) == message


def test_unknown_feature_and_too_few_points():
    with pytest.raises(InputError, match=r"^unknown feature 'hyperboloid'; known features: circle2d, circle3d, cone, "):
        compare("hyperboloid", REF, _sub(), PTS)
    with pytest.raises(InputError, match=r"^comparing a cone needs at least 2 data points, got 1$"):
        compare("cone", REF, _sub(), PTS[:1])


def test_a_reference_that_is_not_certified_is_flagged():
    ref = dict(REF, status="uncertified")
    res = compare("cone", ref, _sub(), PTS)
    assert "the reference's status is 'uncertified', not 'certified'; the comparison uses the bounds it carries" \
        in res.warnings
    assert not compare("cone", dict(REF, status="certified"), _sub(), PTS).warnings


def test_nist_fit_lines_become_a_result_in_nist_conventions():
    from reference.compare.submission import submission_from_nist

    cone = submission_from_nist("cone", ["1", "2", "3", "0", "0", "1", "4.5", "30"])
    assert cone == {"feature": "cone", "parameters": {"point": ["1", "2", "3"], "direction": ["0", "0", "1"],
                                                       "distance": "4.5", "apex_angle_deg": "30"}}
    line = submission_from_nist("line2d", ["1.5", "7", "2", "0.6", "0", "0.8"])
    assert line["parameters"] == {"point": ["1.5", "2"], "direction": ["0.6", "0.8"]}
    with pytest.raises(InputError, match=r"^a NIST sphere \.fit file has 4 numbers, got 3$"):
        submission_from_nist("sphere", ["1", "2", "3"])
    with pytest.raises(InputError, match=r"^a NIST line2d \.fit file must have exactly one direction component "
                                         r"equal to 0, got 2$"):
        submission_from_nist("line2d", ["1", "2", "3", "0", "0", "1"])
    with pytest.raises(InputError, match=r"^NIST \.fit files are defined for .*, not for 'torus'$"):
        submission_from_nist("torus", ["1"])
