"""One mistake, one diagnostic: spec/errors.md promises that follow-on errors are
suppressed. Valid models are broken in one place at a time — a definition's value
replaced by something wrong, or one use of a name misspelt — and each broken file must
give exactly one diagnostic, located at the mistake.

The models: the acceptance models, an articulated one with frame arrays, functions and
lets inside loops (where echo errors used to come from: 'a object has no attribute ...'),
and a sample of the mistakes in each model of models/.
"""
import os
import re
import shutil

import pytest

from dagc import ast
from dagc.diagnostics import DagError
from dagc.frontend import load_model
from dagc.parser import parse_text

from dagc import tree

from helpers import ACCEPTANCE, ROOT

ARTICULATED = """model hand;
param raw[6]    : global = 100 in [0, 255] "sensor values";
param gain[6]   : static = 0.01;
param offset[6] : static = 40;
let seg = [0.045, 0.028, 0.02];
let knuckles = [(0.02, 0.09, 0), (0, 0.095, 0)];
fn angle(k) = gain[k] * (raw[k] - offset[k]);
fn pad(f, u) = f.at(u, 0.01, 0.004);
frame palm = frame(origin: (0, 0, 0));
frame joint[2][3];
node tip[2][3];
node side[2][3];
ghost wrist = palm.at(0, -0.02, 0);
for f in 0..2 {
  let kn = knuckles[f];
  for k in 0..3 {
    let base = if k == 0 { palm.child(kn.x, kn.y, kn.z) }
               else { joint[f][k - 1].child(0, seg[k - 1], 0) };
    let bent = base.rotate_x(angle(3 * f + k));
    joint[f][k] = bent;
    tip[f][k] = pad(bent, 0);
    side[f][k] = pad(joint[f][k], 0.005) + 0.001 * (wrist - palm.o);
  }
}
triangle tip[0][0], tip[0][1], side[0][1];
quad tip[1][0], tip[1][1], side[1][1], side[1][0];
landmark fingertip = tip[1][2];
lod coarse = [tip[f][2] for f in 0..2];
"""


def statements(body):
    for st in body:
        yield st
        for inner in ("body", "then", "orelse"):
            sub = getattr(st, inner, None)
            if isinstance(sub, tuple):
                yield from statements(sub)


def value_of(st):
    if isinstance(st, ast.ParamDecl):
        return st.default
    if isinstance(st, ast.FnDecl):
        return st.body
    return getattr(st, "value", None)


def subexpressions(e):
    """Every expression under (and including) an expression."""
    stack = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, ast.Expr):
            yield x
        if isinstance(x, ast.KwArg):
            stack.append(x.value)
        elif isinstance(x, ast.Expr):
            for v in vars(x).values():
                if isinstance(v, ast.Expr):
                    stack.append(v)
                elif isinstance(v, tuple):
                    stack.extend(i for i in v if isinstance(i, (ast.Expr, ast.KwArg)))
                elif isinstance(v, ast.Iterable):
                    stack.extend(i for i in vars(v).values() if isinstance(i, ast.Expr))


def offset(text, line, col):
    lines = text.split("\n")
    return sum(len(l) + 1 for l in lines[:line - 1]) + col - 1


def splice(text, loc, new):
    a = offset(text, loc.line, loc.col)
    b = offset(text, loc.end_line, loc.end_col)
    return text[:a] + new + text[b:], (loc.line, loc.col)


def mistakes(text):
    """(label, broken text, (line, col) of the mistake) for every one-place mistake."""
    f = parse_text(text, "<base>")
    out = []
    for st in statements(f.body):
        v = value_of(st)
        if v is None or v.loc.line == 0:
            continue
        src = text[offset(text, v.loc.line, v.loc.col):offset(text, v.loc.end_line,
                                                                v.loc.end_col)]
        wrong = [("unknown name", "nope"), ("bad attribute", f"({src}).nope")]
        if not isinstance(st, (ast.Let, ast.FnDecl)):
            # A let or a function may be of any type: one of the wrong type is reported
            # where it is used, at each use.
            wrong.append(("string", f'"{src[:3]}"'))
        for label, new in wrong:
            broken, at = splice(text, v.loc, new)
            out.append((f"{label} in line {v.loc.line}", broken, at))
        for x in subexpressions(v):
            where = f"{x.loc.line}:{x.loc.col}"
            if isinstance(x, ast.Name) and x.id not in ("pi", "true", "false"):
                broken, at = splice(text, x.loc, x.id + "q")
                out.append((f"misspelt name '{x.id}' at {where}", broken, at))
            elif isinstance(x, ast.Call) and x.func != "frame":
                broken, at = splice(text, x.func_loc, x.func + "q")
                out.append((f"misspelt function '{x.func}' at {where}", broken, at))
            elif isinstance(x, ast.Index):
                broken, at = splice(text, x.index.loc, "999999")
                out.append((f"index out of range at {where}", broken, at))
            elif isinstance(x, ast.Num) and not isinstance(st, (ast.Let, ast.FnDecl)):
                broken, at = splice(text, x.loc, '"1"')
                out.append((f"a string for a number at {where}", broken, at))
    return out


# The project's own models (models/): every k-th mistake, up to this many per model.
PER_PROJECT_MODEL = 60


def cases():
    models = os.path.join(ACCEPTANCE, "models")
    bases = [("articulated.dag", ARTICULATED, models, 0)]
    for name in sorted(os.listdir(models)):
        if name.endswith(".dag"):
            bases.append((name, open(os.path.join(models, name)).read(), models, 0))
    for path in tree.model_files(os.path.join(ROOT, "models")):
        bases.append((os.path.relpath(path, ROOT), open(path).read(), os.path.dirname(path),
                      PER_PROJECT_MODEL))
    out = []
    for name, text, where, limit in bases:
        found = mistakes(text)
        if limit and len(found) > limit:
            step = len(found) / limit
            found = [found[int(i * step)] for i in range(limit)]
        for label, broken, at in found:
            out.append(pytest.param(broken, at, where, id=f"{name}: {label}"))
    return out


@pytest.fixture(scope="module")
def workdirs(tmp_path_factory):
    """A copy of each model's folder (its data files), per folder."""
    made = {}

    def get(folder):
        if folder not in made:
            d = tmp_path_factory.mktemp("one_mistake")
            for f in os.listdir(folder):
                if os.path.isfile(os.path.join(folder, f)):
                    shutil.copy(os.path.join(folder, f), d / f)
            made[folder] = d
        return made[folder]
    return get


def test_the_base_model_is_valid(tmp_path):
    path = tmp_path / "articulated.dag"
    path.write_text(ARTICULATED)
    load_model(str(path))


@pytest.mark.parametrize("text,at,folder", cases())
def test_one_mistake_one_diagnostic(workdirs, text, at, folder, request):
    path = workdirs(folder) / "broken.dag"
    path.write_text(text)
    from dagc.diagnostics import SOURCES
    SOURCES.texts.pop(str(path), None)
    try:
        load_model(str(path))
    except DagError as e:
        diagnostics = e.diagnostics
    else:
        # The one mistake that may be no mistake: weights read 0 at any index they do not
        # hold (spec/language.md), so weights[999999] is valid.
        assert text.count("999999") == 1 and "index" in request.node.name, "no error"
        return
    got = [(d.loc.line, d.loc.col, d.message) for d in diagnostics]
    assert len(got) == 1, "\n".join(f"{l}:{c}: {m}" for l, c, m in got)
    d = diagnostics[0]
    # At the mistake, or in a function's body with a note at the call that passed it.
    assert at[0] in [d.loc.line] + [n.loc.line for n in d.notes], got
    assert " a object" not in d.message and "'<" not in d.message
    # In English: "an array", "weights" (not "a array", "a weights").
    assert not re.search(r"\ba (?!one|uni|use)[aeiou]|\ba weights\b", d.message), d.message
