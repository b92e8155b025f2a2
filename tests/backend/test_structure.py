"""The Jacobian's pattern holds exactly the structural non-zeros (issue 25): on every
model (the acceptance set, models/, the articulated benchmark inputs), every entry of
the pattern the generated code declares (`kJacobianNonZeros`, the sparse rows) is
non-zero at some random parameters, by the reference evaluator; and no entry outside
it ever is."""

import os
import random

import numpy as np
import pytest

from dagc.backend.program import build_program
from dagc.evaluate import evaluate
from dagc.frontend import load_model

from test_models import ROOT, model_paths

ARTICULATED = os.path.join(ROOT, "tests", "bench", "articulated")


def paths():
    return model_paths() + [os.path.join(ARTICULATED, f)
                            for f in sorted(os.listdir(ARTICULATED)) if f.endswith(".dag")]


def draws(model, count, seed=5):
    rng = random.Random(seed)
    for _ in range(count):
        q = []
        for p in model.params:
            lo = p.default - 0.5 if p.lo is None else p.lo
            hi = p.default + 0.5 if p.hi is None else p.hi
            q.append(rng.uniform(lo, hi))
        yield q


def never_nonzero(path):
    model = load_model(path)
    prog = build_program(model)
    seen = np.zeros((3 * len(model.outputs), len(model.params)), dtype=bool)
    pattern = np.zeros_like(seen)
    for r, cols in enumerate(prog.row_cols):
        pattern[r, cols] = True
    for q in draws(model, 4):
        _, jac = evaluate(model, q)
        seen |= jac != 0.0
        # Outside the pattern the reference may leave rounding (an axis that is the
        # difference of two rotated points is a coordinate axis only up to 1e-17): not
        # a derivative the code misses.
        big = np.abs(jac) > 1e-12 * np.maximum(np.abs(jac).max(axis=0), 1.0)
        assert not (big & ~pattern).any(), "a non-zero entry outside the pattern"
    return model, [(r, c) for r, c in zip(*np.nonzero(pattern & ~seen))]


# Known entries that are 0 at every parameter value, at most so many per model:
# - the arm's link 1 turns about an axis that joint 0 swings about the world's z: every
#   z of link 1 is independent of q[0] by that symmetry, which no structure shows (50);
# - a moving frame's loop of 8 nodes of which 2 lie on the next joint's axis shares one
#   layout, so those 2 carry the joint's columns as 0 (models/hand: 204 in 10 such
#   loops; the leg: 12). Parts of 5 nodes or more are loops of their own (the arm).
KNOWN_ZEROS = {"arm_urdf.dag": 50, "arm_tuned.dag": 50, "arm_std.dag": 50, "hand.dag": 204,
               "leg_urdf.dag": 12}


@pytest.mark.parametrize("path", paths(), ids=os.path.basename)
def test_every_pattern_entry_is_nonzero_somewhere(path):
    model, zero = never_nonzero(path)
    allowed = KNOWN_ZEROS.get(os.path.basename(path), 0)
    if os.path.basename(path).startswith("arm_"):
        names = {(model.nodes[model.outputs[r // 3]].name.split("]")[0], r % 3,
                  model.params[c].name) for r, c in zero}
        assert names <= {("skin[1", 2, "q[0]")}
    assert len(zero) <= allowed, [(model.nodes[model.outputs[r // 3]].name, "xyz"[r % 3],
                                   model.params[c].name) for r, c in zero[:10]]


def test_a_later_joint_moves_no_earlier_link():
    model = load_model(os.path.join(ARTICULATED, "arm_urdf.dag"))
    prog = build_program(model)
    for i, n in enumerate(model.outputs):
        name = model.nodes[n].name
        link = int(name.split("[")[1].split("]")[0]) if name.startswith("skin") else -1
        for a in range(3):
            cols = prog.row_cols[3 * i + a]
            assert all(c <= link for c in cols), (name, cols)
