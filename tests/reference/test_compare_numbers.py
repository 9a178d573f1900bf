"""What a submitted number means (issue 11): a JSON number is the binary64 double it denotes, a string counts at its
written digits, and ``"numbers"`` says otherwise for a whole submission."""
from __future__ import annotations

import glob
import json
import math
import random
from decimal import Decimal, localcontext
from pathlib import Path

import pytest
from mpmath import mp

from reference.compare import compare, compare_dataset
from reference.compare.submission import binary64_halfwidth, parse_submission, quantization
from reference.errors import InputError
from reference.numerics.numbers import JSONNumber

from .compare_cases import ref_block

OPEN = Path(__file__).resolve().parents[2] / "datasets" / "open"


def _doubles(n=400, seed=11):
    rng = random.Random(seed)
    out = [0.0, 1.0, -1.0, 0.5, 2.0, 0.1, 1e-300, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308 / 1e220]
    for _ in range(n):
        out.append(rng.choice((-1, 1)) * rng.random() * 10.0 ** rng.randint(-320, 99))
    return [f for f in out if abs(f) < 1e100]


@pytest.mark.parametrize("f", _doubles())
def test_the_box_of_a_double_covers_its_rounding_interval_and_little_more(f):
    """[d − h, d + h] ⊇ [f − ulp(f)/2, f + ulp(f)/2] for d = repr(f), and h ≤ 1.1·ulp(f)."""
    d = Decimal(repr(f))
    h = binary64_halfwidth(d)
    with localcontext() as ctx:
        ctx.prec = 3000
        exact, half = Decimal(f), Decimal(math.ulp(f)) / 2
        assert d - h <= exact - half and exact + half <= d + h
        assert h <= Decimal("1.1") * Decimal(math.ulp(f))


@pytest.mark.parametrize("raw, numbers, expected", [
    (JSONNumber("1.0"), None, Decimal("1.2e-16")),            # 2⁻⁵³ rounded up: a JSON number is a double
    (1.0, None, Decimal("1.2e-16")),                          # so is a Python float
    (1, None, Decimal("1.2e-16")),                            # and an integer
    (JSONNumber("0"), None, Decimal("2.5e-324")),             # 0 is the double 0: half the least subnormal
    ("1.0", None, Decimal("0.05")),                           # a decimal string: its written digits
    (Decimal("1.0"), None, Decimal("0.05")),
    ("1.0", "binary64", Decimal("1.2e-16")),                  # unless the submission says its strings are doubles
    (JSONNumber("1.0"), "decimal", Decimal("0.05")),          # or that every number counts at its digits
    (1.0, "decimal", Decimal("0.05")),
    (JSONNumber("1.0000000000000000000"), None, Decimal("5e-20")),   # 20 digits: no double's repr
    (JSONNumber("1e-400"), None, Decimal("5e-401")),          # below every double: its written digits
    ("1.00000000000000000000", "binary64", Decimal("5e-21")),
])
def test_quantization_by_kind_of_number(raw, numbers, expected):
    d = raw if isinstance(raw, Decimal) else Decimal(repr(raw)) if isinstance(raw, float) else Decimal(raw)
    assert quantization(raw, d, numbers) == expected


def test_an_unknown_numbers_rule_is_one_sentence():
    with pytest.raises(InputError) as e:
        parse_submission("sphere", {"parameters": {"center": [0, 0, 0], "radius": 1}, "numbers": "float64"})
    assert str(e.value) == ("unknown numbers rule 'float64'; give \"binary64\" (every number, strings too, is the "
                            "double it denotes) or \"decimal\" (every number counts at its written digits)")


def test_a_perfect_0_0_1_normal_decides_the_tilt():
    """The issue's example: [0, 0, 1] as JSON numbers is exact to ~1e-16; as strings "1" it is ±0.5 per component."""
    mp.dps = 50
    pts = [["1", "0", "0"], ["0", "1", "0"], ["-1", "0", "0"], ["0", "-1", "0"], ["2", "2", "0"]]
    ref = ref_block({"point": [mp.mpf(0)] * 3, "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}, bound="1e-30")
    as_numbers = json.loads('{"parameters": {"point": [0, 0, 0], "normal": [0, 0, 1]}}', parse_float=JSONNumber)
    res = compare("plane", ref, as_numbers, pts, mpe_angle="1e-12", mpe_length="1e-12")
    assert res.measures["tilt"].verdict == "conformance" and res.verdict == "conformance"
    assert res.measures["tilt"].bound < mp.mpf("1e-15")
    as_strings = {"parameters": {"point": ["0", "0", "0"], "normal": ["0", "0", "1"]}}
    res = compare("plane", ref, as_strings, pts, mpe_angle="1e-12", mpe_length="1e-12")
    assert res.measures["tilt"].verdict == "undecided" and res.measures["tilt"].bound > mp.mpf("0.1")
    res = compare("plane", ref, {**as_strings, "numbers": "binary64"}, pts, mpe_angle="1e-12", mpe_length="1e-12")
    assert res.measures["tilt"].verdict == "conformance"


def _scale(ds):
    pts = [[float(x) for x in row] for row in ds["points"]]
    if ds.get("coordinates", ds["reference"].get("coordinates")) == "polar":
        return max(abs(r[0]) for r in pts)
    c = [sum(col) / len(pts) for col in zip(*pts)]
    return max(math.dist(p, c) for p in pts)


def _one_per_feature():
    seen = {}
    for f in sorted(glob.glob(str(OPEN / "*-average-001.json"))):
        ds = json.loads(Path(f).read_text())
        seen.setdefault((ds["feature"], ds.get("criterion", "orthogonal")), f)
    return sorted(seen.values())


@pytest.mark.parametrize("path", _one_per_feature(), ids=lambda p: Path(p).stem)
def test_a_json_dumped_float64_reference_scores_conformance_at_1e_9_of_the_scale(path):
    """Acceptance: the reference rounded to float64 and written by json.dumps conforms at MPE 1e-9 × scale, and
    every bound is within 1000 float64 roundings (half an ulp of the largest parameter magnitude it involves)."""
    ds = json.loads(Path(path).read_text())
    s = _scale(ds)
    P = ds["reference"]["parameters"]
    floats = {k: ([[float(x) for x in r] for r in v] if v and isinstance(v[0], list) else [float(x) for x in v])
              if isinstance(v, list) else float(v) for k, v in P.items()}      # a flat's directions are rows
    doc = json.loads(json.dumps({"feature": ds["feature"], "parameters": floats}), parse_float=JSONNumber)
    res = compare_dataset(ds, doc, mpe_length=repr(1e-9 * s), mpe_angle="1e-9")
    assert res.verdict == "conformance", {k: (m.verdict, m.bound) for k, m in res.measures.items()}
    lengths = [abs(x) for k, v in floats.items() if k not in ("direction", "normal", "apex_angle_deg", "directions")
               for x in (v if isinstance(v, list) else [v])]
    rounding = {"length": 2.0 ** -53 * max(lengths + [s]), "angle": 2.0 ** -53}
    for name, m in res.measures.items():
        assert m.bound <= 1000 * rounding[m.kind], (name, m.bound, rounding[m.kind])
