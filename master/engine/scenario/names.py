"""Names in a scenario: ``unit.variable`` references, glob patterns, did-you-mean hints,
and values checked against an FMI type.

A name that is literally the name of a variable (or unit) means that one, even when it
contains glob characters: ``consumerFeed.X[1]`` is the Modelica array element ``X[1]``
when the FMU has it. Only a name that matches nothing literally is read as a glob
(:func:`select`)."""
from __future__ import annotations

import difflib
import math
import re
from typing import Any, Iterable, List, Optional, Sequence, Tuple

from master.engine.fmi import Variable


def hint(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def as_number(x):
    """x, or float(x) for strings such as '1e5' (YAML 1.1 reads those as strings)."""
    if isinstance(x, str):
        try:
            return float(x)
        except ValueError:
            return x
    return x


def positive_number(ck, key: str, raw, expect: str):
    """``raw`` (a number or a numeric string) as a float when it is a finite number > 0;
    otherwise None, with the error ``{expect}, got {raw!r}`` on ``key`` of the checker
    ``ck``. None (not given) is None without an error."""
    if raw is None:
        return None
    value = as_number(raw)
    if not is_number(value) or value <= 0:
        ck.error(key, f"{expect}, got {raw!r}")
        return None
    return float(value)


def coerce_value(var: Variable, value) -> Tuple[Any, Optional[str]]:
    """A YAML value checked against the variable's FMI type: (value, None) or (None, reason)."""
    t = var.type
    if t == "Real":
        value = as_number(value)
        if is_number(value):
            return float(value), None
        return None, f"'{var.name}' is Real; got {value!r}"
    if t in ("Integer", "Enumeration"):
        if isinstance(value, int) and not isinstance(value, bool):
            return value, None
        return None, f"'{var.name}' is {t}; got {value!r}"
    if t == "Boolean":
        if isinstance(value, bool):
            return value, None
        return None, f"'{var.name}' is Boolean (true/false); got {value!r}"
    if t == "String":
        if isinstance(value, str):
            return value, None
        return None, f"'{var.name}' is String; got {value!r}"
    return None, f"'{var.name}' has unsupported type {t}"


def glob_tokens(pattern: str) -> List[Tuple[bool, str]]:
    """Split a glob into (is_wildcard, text): '*', '?' and '[...]' classes are wildcards."""
    tokens, i = [], 0
    while i < len(pattern):
        ch = pattern[i]
        if ch in "*?":
            tokens.append((True, ch))
        elif ch == "[" and pattern.find("]", i + 2) > 0:
            j = pattern.find("]", i + 2)  # a class has at least one character
            tokens.append((True, pattern[i:j + 1]))
            i = j
        else:
            tokens.append((False, ch))
        i += 1
    return tokens


def glob_regex(pattern: str) -> re.Pattern:
    parts = []
    for wild, text in glob_tokens(pattern):
        if not wild:
            parts.append(re.escape(text))
        elif text == "*":
            parts.append("(.+?)")
        elif text == "?":
            parts.append("(.)")
        else:  # [abc] / [!abc]
            body = text[1:-1]
            body = "^" + body[1:] if body.startswith("!") else body
            parts.append("([" + body.replace("\\", "\\\\") + "])")
    return re.compile("^" + "".join(parts) + "$")


def wildcards(pattern: str) -> int:
    return sum(wild for wild, _ in glob_tokens(pattern))


def substitute(pattern: str, groups: Sequence[str]) -> str:
    it = iter(groups)
    return "".join(next(it) if wild else text for wild, text in glob_tokens(pattern))


def select(pattern: str, names: Iterable[str]) -> List[str]:
    """The names ``pattern`` means: itself when it is one of them literally, else the names
    its glob matches (in their order)."""
    names = list(names)
    if pattern in names:
        return [pattern]
    rx = glob_regex(pattern)
    return [n for n in names if rx.match(n)]


def split_ref(ref: str, units: Iterable[str] = ()) -> Tuple[str, str]:
    """'unit.variable' -> (unit, variable); the variable may itself contain dots. A unit
    name may contain dots too (units of a flattened SSP system, ``SuT.mass``): the longest
    of ``units`` the reference starts with (then a dot) is the unit, else the text up to
    the first dot."""
    ref = ref.strip()
    known = [u for u in units if ref.startswith(u + ".") and len(ref) > len(u) + 1]
    if known:
        unit = max(known, key=len)
        return unit, ref[len(unit) + 1:]
    unit, dot, var = ref.partition(".")
    if not dot or not unit or not var:
        raise ValueError(f"'{ref}' is not of the form unit.variable")
    return unit, var
