"""The rows a board shows: runs that agree in every number merged, oracle-input runs set apart.

- A method scored in several modes (strict, matlab, ...) with identical numbers (counts and
  frames exactly, metrics and CIs to :data:`DECIMALS` decimals) is one row whose mode reads e.g. ``strict = matlab``; its source cell links every
  run file. Modes that differ stay separate rows.
- Every row says what the method was given (``inputs``: ``images`` for a detector, ``GT boxes +
  noise`` for a baseline fed the annotated boxes, ...). Rows whose inputs include ground truth
  (:func:`uses_ground_truth`) are ranked in their own section under the board's table, never among
  methods that see only images. Tracking boards (:mod:`mvbench.leaderboard.tracking`) rank their
  runs apart with the same helpers, title and sentence.
"""
from __future__ import annotations

import re
from dataclasses import replace
from operator import attrgetter
from typing import Callable, Sequence, TypeVar

from mvbench.leaderboard.boards import Entry

#: what a detector is given; the default of ``leaderboard add --inputs`` and of every quoted row
IMAGES = "images"
#: the inputs of a run file that predates the field
NOT_STATED = "not stated"
#: inputs that name ground truth (annotations) make a run an oracle-input run
_GT_RE = re.compile(r"\b(gt|ground[ -]?truth|annotat\w*)\b", re.IGNORECASE)
_MODE_ORDER = {"paper": 0, "strict": 1, "pyeval": 2, "matlab": 3}


def uses_ground_truth(inputs: str) -> bool:
    """Do these inputs include ground truth (GT boxes, annotated positions, ...)?"""
    return bool(_GT_RE.search(inputs or ""))


#: the sentence over a board's section of runs whose inputs include ground truth
ORACLE_TEXT = ("These runs were given ground truth (see the inputs column), so they are ranked apart "
               "from the methods above, which see only images; their numbers bound what the method's "
               "later stages can do, not what a detector gets.")


def oracle_title(board_title: str) -> str:
    """The heading of a board's section of runs fed ground truth."""
    return f"{board_title}: runs fed ground truth"


#: metrics and CI bounds (percent) are compared at this many decimals: the modes sum distances in
#: different orders, so the same matches may differ in the last binary digit (1e-14), never more
DECIMALS = 9


def _r(v):
    return None if v is None else round(float(v), DECIMALS)


def _numbers(e: Entry) -> tuple:
    return (tuple(sorted((k, _r(v)) for k, v in e.metrics.items())),
            tuple(sorted((k, tuple(_r(x) for x in v)) for k, v in e.ci.items())),
            tuple(sorted((e.counts or {}).items())), e.frames,
            (_r((e.beside or {}).get("MODA")), tuple(_r(x) for x in (e.beside or {}).get("ci") or ())))


def _key(e: Entry) -> tuple | None:
    """Rows with equal keys are the same predictions scored alike (mode aside); None: never merged."""
    if e.run is None:
        return None
    s = e.run.settings
    return (e.board, e.method, e.run.method["sha256"], e.mask, s.get("mask_mode"), e.inputs, e.note,
            e.citation, _numbers(e))


def merge_identical_modes(entries: list[Entry]) -> list[Entry]:
    """Computed rows that differ only in their mode become one row (``strict = matlab``)."""
    groups: dict[tuple, list[Entry]] = {}
    out: list[Entry | tuple] = []
    for e in entries:
        k = _key(e)
        if k is None:
            out.append(e)
        elif k in groups:
            groups[k].append(e)
        else:
            groups[k] = [e]
            out.append(k)
    merged = []
    for item in out:
        if isinstance(item, Entry):
            merged.append(item)
            continue
        es = sorted(groups[item], key=lambda e: (_MODE_ORDER.get(e.mode, 9), e.source))
        if len(es) == 1:
            merged.append(es[0])
        else:
            merged.append(replace(es[0], mode=" = ".join(e.mode for e in es),
                                  also=tuple(e.source for e in es[1:])))
    return merged


R = TypeVar("R")


def split_sections(entries: Sequence[R], inputs: Callable[[R], str] = attrgetter("inputs")) -> tuple[list[R], list[R]]:
    """(rows of methods that see only their stated non-GT inputs, rows fed ground truth), each in
    the given order. ``inputs`` reads a row's inputs (an :class:`Entry`'s attribute by default; a
    tracking row passes its own getter)."""
    main = [e for e in entries if not uses_ground_truth(inputs(e))]
    oracle = [e for e in entries if uses_ground_truth(inputs(e))]
    return main, oracle
