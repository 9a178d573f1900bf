"""Why a verdict is what it is: the dominant source of a measure's uncertainty, and what to do about it.

A measure's standard uncertainty combines two half-widths
(:mod:`.uncertainty`): b_ref from the reference's certified bounds and b_q from
the submission's quantization.  b_q is split further by parameter: the
measure's half-width over the box of one submitted parameter alone (the others
as written).  The dominant source is the largest of b_ref and these:

* ``"reference bound"`` — the reference resolves the measure no better; no
  submission can make U smaller;
* ``"quantization of parameters.<name>"`` — that parameter's rounding.  Written
  as decimal strings (or read at their digits), more digits or JSON numbers
  make it smaller; read as binary64 doubles, it is already half an ulp.

An undecided verdict (ISO 14253-1: neither |m| + U ≤ MPE nor |m| − U > MPE)
has one of two causes, which the sentence names: U itself is not below the
MPE (nothing the value could be would decide it), or |m| lies within U of the
MPE.  All functions are pure.

References
----------
ISO 14253-1:2017, 5.2–5.3; JCGM 100:2008 (GUM) 5.1.2.
"""
from __future__ import annotations

from mpmath import mp

__all__ = ["REFERENCE_BOUND", "dominant_source", "why_undecided"]

REFERENCE_BOUND = "reference bound"


def dominant_source(b_ref, per_parameter: dict):
    """The name of the largest half-width: ``"reference bound"`` or ``"quantization of parameters.<name>"``.

    ``per_parameter`` maps a submitted parameter's name to the measure's
    half-width over that parameter's quantization box alone.  None when every
    half-width is 0 (an exact comparison).
    """
    best_name, best = None, b_ref
    for name, b in per_parameter.items():
        if b > best:
            best_name, best = name, b
    if not best > 0:
        return None
    return REFERENCE_BOUND if best_name is None else f"quantization of parameters.{best_name}"


def _advice(source, read_as: dict) -> str:
    if source == REFERENCE_BOUND:
        return ("the reference's certified bound dominates, so no submission can make U smaller: the MPE is below "
                "what this reference resolves")
    name = source.rsplit(".", 1)[1]
    if read_as.get(name) == "binary64":
        return (f"parameters.{name} is read as binary64 doubles, known to half an ulp: only a result carried in "
                f"more than double precision (written as decimal strings with more digits) can make U smaller")
    return (f"parameters.{name} counts at its written digits: write it with more digits, or send it as JSON numbers "
            f"(or say \"numbers\": \"binary64\" if its strings are doubles)")


def why_undecided(label: str, value, U, mpe, source, read_as: dict, fmt) -> str:
    """One sentence for an undecided measure: which condition failed, the dominant source, and what to do.

    ``fmt`` writes a bound (rounded up) and ``read_as`` maps each submitted
    parameter to ``"binary64"`` or ``"decimal"`` (how its numbers were read).
    """
    mpe_s = f"{mpe:g}"
    if U >= mp.mpf(str(mpe)):
        head = (f"the {label} is undecided because its expanded uncertainty U = {fmt(U)} is not below the MPE "
                f"{mpe_s}, so no value could show conformance")
    else:
        head = (f"the {label} is undecided because |value| = {mp.nstr(abs(value), 3)} lies within U = {fmt(U)} of "
                f"the MPE {mpe_s}")
    if source is None:
        return head
    return f"{head}; U comes mostly from the {source}: {_advice(source, read_as)}"
