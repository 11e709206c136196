"""The paper's printed claims, read from ``reference/paper_values.json`` (the one copy).

Every number of the paper that the report prints or compares with comes from this file, by
claim id (:func:`printed`); none is typed into the section code.  A printed number counts as
reproduced when ours rounds to its printed significant digits (:func:`rounds_to`).
"""
from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import rftbench as _pkg

from .._util import InputError

__all__ = ["PAPER_VALUES", "paper_claims", "claim_of", "printed", "rounds_to"]

#: the repository's ``reference/paper_values.json`` (beside the package source)
PAPER_VALUES = Path(_pkg.__file__).resolve().parents[1] / "reference" / "paper_values.json"


@functools.lru_cache(maxsize=1)
def _claims(path: str) -> tuple:
    try:
        return tuple(json.loads(Path(path).read_text())["claims"])
    except FileNotFoundError:
        raise InputError(f"paper values not found: {path} (the report reads the repository's "
                         "reference/paper_values.json)") from None


def paper_claims() -> list[dict]:
    """The claims in the file's order (the order of the report's claims table)."""
    return list(_claims(str(PAPER_VALUES)))


def claim_of(cid: str) -> dict:
    for c in _claims(str(PAPER_VALUES)):
        if c["id"] == cid:
            return c
    raise KeyError(f"no claim {cid!r} in {PAPER_VALUES}")


def printed(cid: str) -> float:
    """The number the paper prints for claim ``cid``."""
    value = claim_of(cid)["value"]
    if value is None:
        raise KeyError(f"claim {cid!r} is qualitative: it prints no number")
    return value


def rounds_to(ours: float, printed: float, digits: int) -> bool:
    """True if ``ours`` agrees with ``printed`` to the printed significant ``digits``
    (|ours - printed| <= half a unit in the last printed place)."""
    if printed == 0:
        return abs(ours) < 0.5 * 10 ** (-digits)
    e = math.floor(math.log10(abs(printed)))
    return abs(ours - printed) <= 0.5 * 10 ** (e - digits + 1) * (1 + 1e-9)
