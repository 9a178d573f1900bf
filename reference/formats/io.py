"""Reading point files: plain ``x y [z]`` tables and NIST ``.ds`` data sets.

The coordinates are kept as the exact decimal strings of the file, so that the
reference fit is the fit of the data as published (docs/conventions.md, "The reference and its bound":
the decimal coordinates are taken as exact).  Nothing here prints; every
failure is an :class:`~reference.errors.InputError` with one sentence that
names the line (and column) at fault.

Two layouts are read:

* **plain tables**: one point per line, two or more coordinates (x y [z], or
  x1 … xn for the n-D features) separated by whitespace or by commas; blank lines and ``#`` comments (whole lines or the
  rest of a line) are ignored;
* **NIST .ds files**: the first line holds the number of points N, then come N
  point lines (tab-separated in NIST's files; any of the separators above is
  accepted).  The count is checked against the lines that follow.

A file is read as ``.ds`` when its name ends in ``.ds`` or when its first data
line holds a single integer (a point never has one coordinate, so the two
cannot be confused).

References
----------
NIST's reference pairs, ``datasets/nist-pairs/README.md`` (".ds format").
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass

from ..errors import InputError, NotFoundError
from ..geometry.base import axis_names

__all__ = ["PointSet", "read_points", "parse_points", "select_columns", "AXIS_NAMES", "MAX_COLUMNS", "axis_names", "POLAR_NAMES", "read_fit", "parse_fit", "format_fit", "write_fit"]

AXIS_NAMES = ("x", "y", "z")
#: the most coordinates a point may have (the n-D features take 4 to 32: reference.geometry.ndim)
MAX_COLUMNS = 64
#: the columns of polar range data: range, azimuth, elevation from the x-y plane (mm, radians)
POLAR_NAMES = ("d", "phi", "theta")

# A plain decimal number, as CMM software writes it: optional sign, digits with an
# optional decimal point, optional exponent.  Stricter than Decimal() on purpose
# (no underscores, no "NaN", no "Infinity", no hex), so that what we certify is
# what a reader of the file sees.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NONFINITE = re.compile(r"[+-]?(?:nan|snan|inf|infinity)", re.IGNORECASE)
_COUNT = re.compile(r"\+?\d+")


@dataclass(frozen=True)
class PointSet:
    """Points read from a file, coordinates as the file's exact decimal strings.

    Attributes
    ----------
    rows : tuple of tuple of str
        One tuple of coordinate strings per point, in file order.
    n_columns : int
        Coordinates per point (2 to ``MAX_COLUMNS``): the points' dimension.
    format : str
        ``"ds"`` (NIST data set with a count line) or ``"table"``.
    source : str
        The file name (or a label for text that came from elsewhere).
    """

    rows: tuple
    n_columns: int
    format: str
    source: str

    def __len__(self) -> int:
        return len(self.rows)


def _read_text(name: str, what: str) -> str:
    if not os.path.exists(name):
        raise InputError(f"the {what} file {name!r} does not exist")
    if os.path.isdir(name):
        raise InputError(f"the {what} file {name!r} is a directory, not a file")
    try:
        with open(name, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise InputError(f"the {what} file {name!r} cannot be read ({exc.strerror or exc})") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"the {what} file {name!r} is not a text file") from None


def read_points(path, *, nist: bool | None = None) -> PointSet:
    """Read a point file (plain table or NIST ``.ds``).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    nist : bool, optional
        Force (True) or forbid (False) the ``.ds`` layout; by default it is
        recognised from the name or the first line.

    Raises
    ------
    InputError
        With one sentence: missing or unreadable file, empty file, wrong column
        count, a value that is not a finite number, a count that does not match.
    """
    name = os.fspath(path)
    text = _read_text(name, "points")
    if nist is None and name.lower().endswith(".ds"):
        nist = True
    return parse_points(text, source=name, nist=nist)


def _fields(line: str) -> list[str]:
    if "," in line:
        return [f.strip() for f in line.split(",")]
    return line.split()


def _check_number(tok: str, lineno: int, col: int, where: str) -> str:
    if _NUMBER.fullmatch(tok):
        return tok
    if tok == "":
        raise InputError(f"{where}line {lineno}, column {col} is empty")
    if _NONFINITE.fullmatch(tok):
        raise InputError(f"{where}line {lineno}, column {col}: {tok!r} is not a finite number")
    raise InputError(f"{where}line {lineno}, column {col}: {tok!r} is not a number (mark header lines with '#')")


def parse_points(text: str, *, source: str = "<text>", nist: bool | None = None) -> PointSet:
    """Parse the text of a point file; see :func:`read_points`."""
    where = "" if source == "<text>" else f"{source}: "
    data = []  # (line number, fields)
    for lineno, line in enumerate(text.splitlines(), 1):
        body = line.split("#", 1)[0].strip()
        if body:
            data.append((lineno, _fields(body)))
    if not data:
        raise InputError(f"{where}the file has no points")

    count = None
    first_no, first = data[0]
    if nist is None:
        nist = len(first) == 1 and bool(_COUNT.fullmatch(first[0]))
    if nist:
        if len(first) != 1 or not _COUNT.fullmatch(first[0]):
            raise InputError(
                f"{where}line {first_no} of a NIST .ds file must hold the number of points, got {' '.join(first)!r}"
            )
        count = int(first[0])
        data = data[1:]
        if not data:
            raise InputError(f"{where}the file has a count line but no points")

    ncol = len(data[0][1])
    if not 2 <= ncol <= MAX_COLUMNS:
        raise InputError(
            f"{where}line {data[0][0]} has {ncol} values; a point needs 2 to {MAX_COLUMNS} coordinates"
        )
    rows = []
    for lineno, fields in data:
        if len(fields) != ncol:
            raise InputError(
                f"{where}line {lineno} has {len(fields)} values, but the first point has {ncol}"
            )
        rows.append(tuple(_check_number(t, lineno, j, where) for j, t in enumerate(fields, 1)))
    if count is not None and count != len(rows):
        raise InputError(
            f"{where}line {first_no} gives the number of points as {count}, but the file holds {len(rows)}"
        )
    return PointSet(rows=tuple(rows), n_columns=ncol, format="ds" if nist else "table", source=source)


def _axis_index(token: str, n_columns: int) -> int:
    t = token.strip().lower()
    names = axis_names(n_columns) if n_columns > 3 else AXIS_NAMES[:n_columns]
    if t in names:
        return names.index(t)
    if t.isdigit() and 1 <= int(t) <= n_columns:
        return int(t) - 1
    shown = ", ".join(names) if n_columns <= 3 else f"{names[0]} … {names[-1]}"
    raise InputError(f"{token.strip()!r} is not a column of these points; use 1 to {n_columns} or {shown}")


def select_columns(points: PointSet, dim: int, columns: str | None = None):
    """The rows reduced to the ``dim`` coordinates a feature needs.

    Parameters
    ----------
    points : PointSet
    dim : int
        Coordinates the feature works in (2 or 3).
    columns : str, optional
        Explicit choice, e.g. ``"x,z"`` or ``"1,3"``.  Without it, a 3-column
        file for a 2D feature is accepted only when exactly one column holds
        the same value on every line (NIST's Line2d files); that column is
        dropped.

    Returns
    -------
    rows : list of tuple of str
    used : tuple of int
        The 0-based columns kept, in order.
    dropped : dict
        0-based index → the constant decimal string of each dropped constant
        column (empty when the columns were chosen explicitly or none was dropped).
    """
    from decimal import Decimal

    nc = points.n_columns
    if columns is not None:
        idx = [_axis_index(t, nc) for t in columns.split(",")]
        if len(idx) != dim:
            raise InputError(f"--columns must name {dim} columns for this feature, got {len(idx)}")
        if len(set(idx)) != len(idx):
            raise InputError(f"--columns names a column twice: {columns!r}")
        return [tuple(r[i] for i in idx) for r in points.rows], tuple(idx), {}
    if nc == dim:
        return [tuple(r) for r in points.rows], tuple(range(nc)), {}
    if nc < dim:
        raise InputError(f"this feature needs {dim} coordinates per point, but the points have {nc}")
    if nc > 3:
        raise InputError(
            f"this feature needs {dim} coordinates per point, but the points have {nc}; choose {dim} with "
            f"--columns, or fit an n-D feature (hyperplane, hypersphere)")
    # nc == 3, dim == 2: drop a column only if it is constant (exact decimal equality)
    const = [
        j for j in range(nc) if all(Decimal(r[j]) == Decimal(points.rows[0][j]) for r in points.rows)
    ]
    if len(const) != 1:
        reason = "no column is constant" if not const else "more than one column is constant"
        raise InputError(
            f"this feature needs 2 coordinates per point, but the points have 3 and {reason}; "
            "choose two with --columns"
        )
    j = const[0]
    idx = tuple(i for i in range(nc) if i != j)
    return [tuple(r[i] for i in idx) for r in points.rows], idx, {j: points.rows[0][j]}


def parse_fit(text: str, feature: str | None = None, *, source: str = "<text>") -> list[str]:
    """The numbers of a NIST ``.fit`` file, one per line, as exact decimal strings.

    With ``feature`` given, the count is checked against NIST's layout for it
    (:data:`reference.formats.nist.FIT_LAYOUTS`).
    """
    from .nist import n_lines

    where = "" if source == "<text>" else f"{source}: "
    out = []
    for lineno, line in enumerate(text.splitlines(), 1):
        body = line.split("#", 1)[0].strip()
        if not body:
            continue
        fields = body.split()
        if len(fields) != 1:
            raise InputError(f"{where}line {lineno} has {len(fields)} values; a .fit file holds one number per line")
        out.append(_check_number(fields[0], lineno, 1, where))
    if not out:
        raise InputError(f"{where}the .fit file holds no numbers")
    if feature is not None and len(out) != n_lines(feature):
        raise InputError(f"{where}a NIST {feature} .fit file holds {n_lines(feature)} numbers, got {len(out)}")
    return out


def read_fit(path, feature: str | None = None) -> list[str]:
    """Read a NIST ``.fit`` file; see :func:`parse_fit`."""
    name = os.fspath(path)
    return parse_fit(_read_text(name, ".fit"), feature, source=name)


def format_fit(feature: str, params: dict, **kwargs) -> str:
    """The text of a NIST ``.fit`` file for fitref canonical parameters.

    Keyword arguments go to :func:`reference.formats.nist.canonical_to_fit` (``digits``,
    and ``fixed_column``/``fixed_value`` for line2d).
    """
    from .nist import canonical_to_fit

    return "".join(line + "\n" for line in canonical_to_fit(feature, params, **kwargs))


def write_fit(path, feature: str, params: dict, **kwargs) -> None:
    """Write a NIST ``.fit`` file (NIST's layout: one number per line, ``\\n`` endings)."""
    text = format_fit(feature, params, **kwargs)
    with open(os.fspath(path), "w", encoding="ascii", newline="\n") as fh:
        fh.write(text)


def read_json(path, what: str, **json_options):
    """A JSON document from a file, or one sentence naming ``what`` (e.g. "dataset file") and the fault."""
    import json
    from pathlib import Path

    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise NotFoundError(f"no {what} at {str(path)!r}") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise InputError(f"the {what} {str(path)!r} cannot be read ({exc.__class__.__name__})") from None
    try:
        return json.loads(text, **json_options)
    except json.JSONDecodeError as exc:
        raise InputError(f"the {what} {str(path)!r} is not valid JSON (line {exc.lineno})") from None
