"""``unit.variable`` patterns and did-you-mean hints: the one matcher of the engine.

Every pattern the engine reads (recording, connections, the per-output and
per-connection options of the algorithms) goes through :func:`select`. A name that is
literally one of the candidates means that one, even when it contains glob characters:
``consumerFeed.X[1]`` is the Modelica array element ``X[1]`` when the FMU has it. Only a
name that matches nothing literally is read as a glob: ``*`` (one or more characters),
``?`` (one character), ``[abc]`` / ``[!abc]`` (a character class).
"""
from __future__ import annotations

import difflib
import re
from typing import Iterable, List, Sequence, Tuple


def hint(name: str, candidates: Iterable[str]) -> str:
    """'; did you mean 'x'?' for the closest candidate, '' when none is close."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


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
