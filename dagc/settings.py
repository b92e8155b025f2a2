"""`--set NAME=VALUE`: parameter settings, one language for dagc and the C++ programs.

The rules are in spec/cli.md (section `--set`). dag::ParamsFromSettings
(runtime/src/eval_json.cc) is the C++ twin; tests/dagc/test_settings.py runs both on the
same settings and requires the same parameter vectors and the same messages.
"""

from __future__ import annotations

import re
from typing import Optional, Sequence

_NUMBER = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
_ELEMENT = re.compile(r"(.+)\[([0-9]+)\]")
_NON_FINITE = ("nan", "inf", "infinity")


class SettingError(ValueError):
    """A setting that cannot be applied; the message says why (a usage error)."""


def edit_distance(a: str, b: str) -> int:
    """Optimal string alignment distance: insertions, deletions, substitutions and swaps
    of neighbours cost 1 each.

    >>> edit_distance("widht", "width"), edit_distance("raw", "rot"), edit_distance("", "ab")
    (1, 2, 2)
    """
    d = [[0] * (len(b) + 1) for _ in range(len(a) + 1)]
    for i in range(len(a) + 1):
        d[i][0] = i
    for j in range(len(b) + 1):
        d[0][j] = j
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            cost = 0 if a[i - 1] == b[j - 1] else 1
            d[i][j] = min(d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                d[i][j] = min(d[i][j], d[i - 2][j - 2] + 1)
    return d[len(a)][len(b)]


def closest(name: str, candidates: Sequence[str]) -> Optional[str]:
    """The candidate nearest to `name` when it is near enough (at most a third of the
    name's letters changed, at least one); the first of equals.

    >>> closest("widht", ["width", "height"]), closest("zzz", ["width"])
    ('width', None)
    """
    best, best_d = None, max(1, len(name) // 3) + 1
    for c in candidates:
        d = edit_distance(name, c)
        if d < best_d:
            best, best_d = c, d
    return best


def groups(names: Sequence[str]) -> list:
    """Parameter names with arrays folded: ['w', 'rot[0]', 'rot[1]'] -> ['w', 'rot[2]']."""
    out, count = [], {}
    for n in names:
        m = _ELEMENT.fullmatch(n)
        if m:
            base = m.group(1)
            if base not in count:
                out.append(base)
            count[base] = count.get(base, 0) + 1
        else:
            out.append(n)
    return [f"{n}[{count[n]}]" if n in count else n for n in out]


def parse_value(setting: str, text: str) -> float:
    if not _NUMBER.fullmatch(text):
        if text.lstrip("+-").lower() in _NON_FINITE:
            raise SettingError(f"--set {setting}: '{text}' is not a finite number")
        raise SettingError(f"--set {setting}: '{text}' is not a number")
    v = float(text)
    if v in (float("inf"), float("-inf")):
        raise SettingError(f"--set {setting}: '{text}' is not a finite number")
    return v


def unknown(setting: str, name: str, names: Sequence[str]) -> SettingError:
    m = _ELEMENT.fullmatch(name)
    if m:
        elements = [n for n in names if n.startswith(m.group(1) + "[")]
        if elements:
            return SettingError(f"--set {setting}: the model has no parameter '{name}' "
                                f"('{m.group(1)}' has {len(elements)} elements: "
                                f"{elements[0]} .. {elements[-1]})")
    folded = groups(names)
    candidates = list(names) + [g[:g.index("[")] for g in folded if g.endswith("]")]
    near = closest(name, candidates)
    if near is not None:
        return SettingError(f"--set {setting}: the model has no parameter '{name}'; "
                            f"did you mean '{near}'?")
    shown = ", ".join(folded[:12]) + (f", and {len(folded) - 12} more" if len(folded) > 12
                                      else "")
    return SettingError(f"--set {setting}: the model has no parameter '{name}' (its "
                        f"parameters: {shown or 'none'})")


def _exact(x: float) -> str:
    """The shortest text that reads back as x, without a trailing '.0' (100, 0.01)."""
    r = repr(float(x))
    return r[:-2] if r.endswith(".0") else r


def apply_settings(params, settings: Sequence[str]) -> list:
    """q from the defaults and the settings, in order. `params`: objects with name,
    default, lo and hi (None when unbounded), in parameter-vector order."""
    q = [p.default for p in params]
    names = [p.name for p in params]
    index = {n: i for i, n in enumerate(names)}
    for s in settings:
        if "=" not in s or not s.split("=", 1)[0].strip(" \t"):
            raise SettingError(f"--set {s}: expected NAME=VALUE")
        name, text = (x.strip(" \t") for x in s.split("=", 1))
        if name in index:
            targets = [index[name]]
        else:
            targets = [i for i, n in enumerate(names) if n.startswith(name + "[")
                       and _ELEMENT.fullmatch(n) and _ELEMENT.fullmatch(n).group(1) == name]
            if not targets:
                raise unknown(s, name, names)
        value = parse_value(s, text)
        for i in targets:
            p = params[i]
            if p.lo is not None and not p.lo <= value <= p.hi:
                # The value as the user wrote it, the bounds to every digit: a value
                # just past a bound must not read as the bound itself.
                raise SettingError(f"--set {s}: {text} is outside the bounds "
                                   f"[{_exact(p.lo)}, {_exact(p.hi)}] of '{p.name}'")
            q[i] = value
    return q


def check_lod(lods: Sequence[str], name: str) -> None:
    """`--lod NAME`: the model must have that lod."""
    if name in lods:
        return
    no = f"--lod {name}: the model has no lod '{name}'"
    near = closest(name, lods)
    if near is not None:
        raise SettingError(f"{no}; did you mean '{near}'?")
    raise SettingError(no + (f" (its lods: {', '.join(lods)})" if lods else " (it has none)"))
