"""Conformance with NIST's public reference pairs (``datasets/nist-pairs``, shipped with fitref).

Every pair is fitted under NIST's criterion (projected for 3D circles) and
compared with NIST's ``.fit`` line by line after converting conventions
(:func:`reference.formats.nist.compare`).  NIST printed about 20 significant digits
of a 60-digit computation; their README found their values within half a unit
(lines, planes, circles) to a few units (spheres, cones) of the last printed
digit, so fitref must agree to within a few units of that digit.  A pair whose
feature is not registered yet is skipped by name, so the test covers every
registered feature and every pair folder.
"""
from __future__ import annotations

import pytest

from reference.geometry import CRITERIA
from reference.formats.io import read_fit, read_points
from reference.formats.nist import FOLDERS, NIST_CRITERION, check_pair
from reference.datasets.suites import NIST_DIR

ROOT = NIST_DIR
TOLERANCE_ULPS = 5  # "a few units in the last digit NIST printed"
DIGITS = 26


def _pairs():
    out = []
    for folder in sorted(p for p in ROOT.iterdir() if p.is_dir()):
        for ds in sorted(folder.glob("*.ds")):
            if ds.with_suffix(".fit").exists():
                out.append(pytest.param(folder.name, ds, id=f"{folder.name}/{ds.stem}"))
    return out


PAIRS = _pairs()


def test_the_pairs_ship_with_the_repository():
    assert len(PAIRS) == 37, f"expected NIST's 37 pairs in {ROOT}, found {len(PAIRS)}"


def test_every_pair_folder_is_a_known_feature():
    folders = sorted(p.name for p in ROOT.iterdir() if p.is_dir())
    assert folders, "no pair folders found"
    unknown = [f for f in folders if f not in FOLDERS]
    assert not unknown, f"pair folders without a fitref feature: {unknown}"


@pytest.mark.slow
@pytest.mark.parametrize("folder, ds", PAIRS)
def test_nist_pair_agrees_to_the_last_printed_digit(folder, ds):
    feature = FOLDERS[folder]
    criterion = NIST_CRITERION[feature]
    if criterion not in CRITERIA.get(feature, ()):
        pytest.skip(f"{feature} ({criterion}) is not registered")
    lines = read_fit(ds.with_suffix(".fit"), feature)
    # 26 certified digits: fitref's own error is far below NIST's 20th digit, so a
    # difference is NIST's (or a convention's), which the comparison must expose
    result, agreement, _ = check_pair(feature, read_points(ds), lines, digits=DIGITS)
    assert result.status == "certified", result.message
    assert result.certified_digits >= DIGITS
    assert len(agreement) == len(lines)
    bad = [f"line {a.line} {a.name}: fitref {a.ours}, NIST {a.nist}, {a.ulps:.1f} units" for a in agreement
           if not a.ulps <= TOLERANCE_ULPS]
    assert not bad, "; ".join(bad)
