"""Free text a run or a quoted row shows (label, citation, note, inputs): one line, and escaped
wherever it is rendered, so no value can split a Markdown table row or inject HTML.

``one_line`` is the rule ``add`` and every loader apply; ``md`` escapes a value for a Markdown
table cell (Markdown and HTML specials), ``code`` wraps a command in a code span that no backtick
inside it can close.
"""
from __future__ import annotations

import re
from typing import Any

from mvbench.errors import FormatError

#: the longest free-text value accepted (characters)
MAX_TEXT = 2000
_CONTROL_RE = re.compile(r"[\x00-\x1f\x7f\u0085\u2028\u2029]")
_MD_SPECIAL_RE = re.compile(r"([\\`*\[\]|])")      # code, emphasis, links, table cells
_ENTITY_RE = re.compile(r"&(?=#?\w+;)")          # an '&' that would start an HTML entity


def one_line(value: Any, what: str, path=None) -> str:
    """``value`` when it is a string of one line (no newline, tab or other control character) of at
    most :data:`MAX_TEXT` characters; FormatError naming ``what`` otherwise."""
    if not isinstance(value, str):
        raise FormatError(f"{what} should be text, found {type(value).__name__}", path)
    bad = _CONTROL_RE.search(value)
    if bad:
        raise FormatError(f"{what} contains the control character {bad.group()!r} (at {bad.start()}): "
                          "free text is one line", path, hint="remove the line break")
    if len(value) > MAX_TEXT:
        raise FormatError(f"{what} is {len(value)} characters long; at most {MAX_TEXT}", path)
    return value


def md(text: Any) -> str:
    """``text`` for a Markdown table cell: ``<``, ``>`` and an entity-like ``&`` as entities, Markdown
    specials backslashed."""
    s = _ENTITY_RE.sub("&amp;", str(text)).replace("<", "&lt;").replace(">", "&gt;")
    return _MD_SPECIAL_RE.sub(r"\\\1", s)


def code(text: Any) -> str:
    """``text`` as a Markdown code span (fenced by more backticks than it contains in a row)."""
    s = str(text)
    run = max((len(m) for m in re.findall(r"`+", s)), default=0)
    fence = "`" * (run + 1)
    pad = " " if s.startswith("`") or s.endswith("`") else ""
    return f"{fence}{pad}{s}{pad}{fence}"
