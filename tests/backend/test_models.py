"""Every acceptance model and every model in models/, compiled with the test driver:
all entry points equal the reference evaluator at the defaults and at random parameters
(the googletest of tests/generated checks the same through CMake, plus finite
differences)."""

import os
import random
import shutil

import pytest

import harness
from dagc import tree
from test_properties import check_against_reference

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
ACCEPTANCE = os.path.normpath(os.path.join(ROOT, "..", "shared", "acceptance", "models"))


def model_paths():
    # Without the acceptance set this is a collection error, never fewer tests.
    if not os.path.isdir(ACCEPTANCE):
        raise FileNotFoundError(f"{ACCEPTANCE}: the acceptance models are missing")
    out = [os.path.join(ACCEPTANCE, f) for f in sorted(os.listdir(ACCEPTANCE))
           if f.endswith(".dag")]
    out += tree.model_files(os.path.join(ROOT, "models"))
    return out


@pytest.mark.skipif(shutil.which(harness.CXX) is None, reason="no C++ compiler")
@pytest.mark.parametrize("path", model_paths(), ids=os.path.basename)
def test_model_matches_reference(path, tmp_path):
    from dagc.frontend import load_model
    model = load_model(path)
    exe = harness.build(model, str(tmp_path), opt="-O0")
    rng = random.Random(11)
    qs = [[p.default for p in model.params]]
    for _ in range(3):
        q = []
        for p in model.params:
            lo = p.default - 0.5 if p.lo is None else p.default + 0.5 * (p.lo - p.default)
            hi = p.default + 0.5 if p.hi is None else p.default + 0.5 * (p.hi - p.default)
            q.append(rng.uniform(lo, hi))
        qs.append(q)
    check_against_reference(model, harness.run(exe, qs), qs)
