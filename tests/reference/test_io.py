"""Point files and NIST .fit files: layouts, exact strings, and one sentence per failure."""
from __future__ import annotations

import re

import pytest

from reference.errors import InputError
from reference.formats.io import format_fit, parse_fit, parse_points, read_fit, read_points, select_columns, write_fit


def test_whitespace_table_keeps_exact_strings():
    ps = parse_points("1.10000 -2.5\t3e-2\n\n# a comment\n  4 5 6   # trailing comment\n")
    assert ps.rows == (("1.10000", "-2.5", "3e-2"), ("4", "5", "6"))
    assert ps.n_columns == 3
    assert ps.format == "table"


def test_comma_separated_table():
    ps = parse_points("1.5, 2.25\n-3,4\n")
    assert ps.rows == (("1.5", "2.25"), ("-3", "4"))
    assert ps.n_columns == 2


def test_ds_recognised_by_count_line_and_checked():
    ps = parse_points("2\n1\t2\t3\n4\t5\t6\n")
    assert ps.format == "ds"
    assert len(ps) == 2


def test_ds_file_by_name(tmp_path):
    f = tmp_path / "sph.ds"
    f.write_text("1\n1 2 3\n")
    ps = read_points(f)
    assert ps.format == "ds" and ps.rows == (("1", "2", "3"),)


def test_ds_by_name_requires_count_line(tmp_path):
    f = tmp_path / "sph.ds"
    f.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(InputError, match=r"line 1 of a NIST \.ds file must hold the number of points, got '1 2 3'"):
        read_points(f)


def test_ds_count_mismatch():
    with pytest.raises(InputError, match="line 1 gives the number of points as 3, but the file holds 2"):
        parse_points("3\n1 2 3\n4 5 6\n")


def test_ds_count_without_points():
    with pytest.raises(InputError, match="the file has a count line but no points"):
        parse_points("5\n")


def test_missing_file(tmp_path):
    f = tmp_path / "nope.txt"
    with pytest.raises(InputError, match=re.escape(f"the points file '{f}' does not exist")):
        read_points(f)


def test_directory_is_not_a_file(tmp_path):
    with pytest.raises(InputError, match="is a directory, not a file"):
        read_points(tmp_path)


def test_binary_file(tmp_path):
    f = tmp_path / "b.txt"
    f.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(InputError, match="is not a text file"):
        read_points(f)


def test_empty_file(tmp_path):
    f = tmp_path / "e.txt"
    f.write_text("\n# only a comment\n   \n")
    with pytest.raises(InputError, match=re.escape(f"{f}: the file has no points")):
        read_points(f)


def test_wrong_column_count_names_the_line():
    with pytest.raises(InputError, match="line 3 has 2 values, but the first point has 3"):
        parse_points("1 2 3\n4 5 6\n7 8\n")


def test_too_many_columns():
    with pytest.raises(InputError, match="line 1 has 65 values; a point needs 2 to 64 coordinates"):
        parse_points(" ".join(["1"] * 65) + "\n")


def test_points_with_n_columns_report_their_dimension():
    # n-D points (issue 15): read exactly, the dimension is the column count
    ps = parse_points("1 2 3 4 5\n6 7 8 9 10.5\n")
    assert ps.n_columns == 5
    assert ps.rows[1] == ("6", "7", "8", "9", "10.5")


def test_a_3d_feature_refuses_n_d_points_in_one_sentence():
    ps = parse_points("1 2 3 4\n5 6 7 8\n")
    with pytest.raises(InputError, match=r"needs 3 coordinates per point, but the points have 4; choose 3 with "
                                         r"--columns, or fit an n-D feature \(hyperplane, hypersphere\)"):
        select_columns(ps, 3)
    rows, used, _ = select_columns(ps, 3, "x1,x2,4")
    assert used == (0, 1, 3) and rows[1] == ("5", "6", "8")


def test_one_column_without_count_is_rejected():
    with pytest.raises(InputError, match="line 1 has 1 values; a point needs 2 to 64 coordinates"):
        parse_points("1.5\n2.5\n", nist=False)


def test_not_a_number_names_line_and_column():
    with pytest.raises(InputError, match=r"line 2, column 3: '5\.0\.1' is not a number \(mark header lines with '#'\)"):
        parse_points("1 2 3\n4 5 5.0.1\n")


def test_header_line_must_be_commented():
    with pytest.raises(InputError, match="line 1, column 1: 'x' is not a number"):
        parse_points("x,y,z\n1,2,3\n")


def test_empty_csv_field():
    with pytest.raises(InputError, match="line 1, column 2 is empty"):
        parse_points("1,,3\n")


@pytest.mark.parametrize("tok", ["nan", "NaN", "inf", "-Infinity", "+inf"])
def test_nan_and_inf_rejected(tok):
    with pytest.raises(InputError, match=f"line 2, column 1: {re.escape(repr(tok))} is not a finite number"):
        parse_points(f"1 2 3\n{tok} 5 6\n")


def test_python_only_number_syntax_rejected():
    # Decimal() would accept these; a reader of the file might not
    for tok in ["1_000", "0x10"]:
        with pytest.raises(InputError, match="is not a number"):
            parse_points(f"{tok} 2\n")


def test_select_columns_drops_the_one_constant_column():
    ps = parse_points("3\n-476.70427 82.1 844.6\n-476.704270 83.2 845.0\n-476.70427 84.0 845.3\n")
    rows, used, dropped = select_columns(ps, 2)
    assert used == (1, 2)
    assert dropped == {0: "-476.70427"}
    assert rows[1] == ("83.2", "845.0")


def test_select_columns_refuses_to_guess():
    ps = parse_points("1 2 3\n4 5 6\n7 8 10\n")
    with pytest.raises(InputError, match="the points have 3 and no column is constant; choose two with --columns"):
        select_columns(ps, 2)
    ps = parse_points("1 2 3\n1 2 6\n")
    with pytest.raises(InputError, match="more than one column is constant"):
        select_columns(ps, 2)


def test_select_columns_explicit():
    ps = parse_points("1 2 3\n4 5 6\n7 8 10\n")
    rows, used, dropped = select_columns(ps, 2, "x,z")
    assert rows == [("1", "3"), ("4", "6"), ("7", "10")] and used == (0, 2) and dropped == {}
    assert select_columns(ps, 2, "3,2")[1] == (2, 1)
    with pytest.raises(InputError, match="--columns must name 2 columns for this feature, got 3"):
        select_columns(ps, 2, "1,2,3")
    with pytest.raises(InputError, match="'w' is not a column of these points; use 1 to 3 or x, y, z"):
        select_columns(ps, 2, "x,w")
    with pytest.raises(InputError, match="--columns names a column twice"):
        select_columns(ps, 2, "x,1")


def test_select_columns_too_few():
    ps = parse_points("1 2\n3 4\n")
    with pytest.raises(InputError, match="this feature needs 3 coordinates per point, but the points have 2"):
        select_columns(ps, 3)


def test_fit_file_round_trip(tmp_path):
    params = {"center": ["1.25", "-2", "3.5"], "radius": "0.75"}
    f = tmp_path / "s.fit"
    write_fit(f, "sphere", params)
    assert f.read_text() == "1.25\n-2.0\n3.5\n1.5\n"
    assert read_fit(f, "sphere") == ["1.25", "-2.0", "3.5", "1.5"]


def test_fit_file_count_checked():
    with pytest.raises(InputError, match="a NIST cylinder .fit file holds 7 numbers, got 4"):
        parse_fit("1\n2\n3\n4\n", "cylinder")
    with pytest.raises(InputError, match="line 2 has 2 values; a .fit file holds one number per line"):
        parse_fit("1\n2 3\n")
    with pytest.raises(InputError, match="the .fit file holds no numbers"):
        parse_fit("\n")


def test_fit_file_unknown_layout():
    with pytest.raises(InputError, match="NIST .fit files are defined for .*, not for 'torus'"):
        format_fit("torus", {})
