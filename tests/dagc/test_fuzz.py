"""Random mutations of the acceptance models: every outcome is a model or a diagnostic.

No input may make dagc raise anything but DagError, hang, or print a traceback. The seed
is fixed so CI is repeatable; set DAGC_FUZZ_SEED and DAGC_FUZZ_CASES to explore further.
"""
import os
import random
import shutil
import signal

import pytest

from dagc.diagnostics import DagError, SOURCES
from dagc.evaluate import evaluate
from dagc.frontend import load_model

from helpers import ACCEPTANCE

CASES = int(os.environ.get("DAGC_FUZZ_CASES", "3000"))
SEED = int(os.environ.get("DAGC_FUZZ_SEED", "20261213"))

TOKENS = ["model", "import", "param", "static", "global", "local", "let", "node", "ghost",
          "frame", "mesh", "weights", "landmarks", "layer", "for", "in", "if", "else",
          "triangle", "quad", "landmark", "lod", "and", "or", "not", ";", "{", "}", "(", ")",
          "[", "]", ",", ":", "=", "==", "<", "+", "-", "*", "/", "%", "^", "..", ".", "0", "1",
          "2.5", "1e400", "-1", "1e-300", "0.0", "x", "face", "c", "i", "w", "rot", "s",
          '"patch.obj"', '"x.csv"', "fixed(0, 0, 0)", "rotate", "transform", "affine", "scale",
          "rotation(quat(0, 0, 0, 0))", "normalize((0, 0, 0))", "frame(origin: (0, 0, 0))",
          "sqrt(-1)", "log(0)", "/*", "*/", "//", '"', "\\", "\n", "mean()", "lerp", "cross",
          "0..100000", "[face[i] for i in 0..3]", "csv", "obj", "fn", "fn g(x) = g(x);",
          "angle(1)", "angle", "pi", "true", ".rotate_x(0.5)", "[2]", "[0][1]",
          "if true { 1 } else { 2 }", "if", "frame jj[2][2];", "joint[1]"]

# Besides the acceptance models: one of the articulated constructs (frame arrays, functions,
# conditional expressions).
ARTICULATED = """model hand;
param raw[6] : global = 100 in [0, 255];
param gain[6] : static = 0.01;
fn angle(k) = gain[k] * (raw[k] - 40);
let seg = [0.045, 0.028, 0.02];
frame palm = frame(origin: (0, 0, 0));
frame joint[2][3];
node tip[2][3];
for f in 0..2 {
  for k in 0..3 {
    let base = if k == 0 { palm.child(0.02 * f, 0.09, 0) } else { joint[f][k - 1].child(0, seg[k - 1], 0) };
    joint[f][k] = base.rotate_x(angle(3 * f + k));
    tip[f][k] = joint[f][k].at(0, 0.01, 0.004);
  }
}
triangle tip[0][0], tip[0][1], tip[0][2];
"""


def mutate(rng, text):
    for _ in range(rng.randint(1, 3)):
        kind = rng.random()
        n = len(text)
        pos = rng.randrange(n + 1)
        if kind < 0.25 and n:                                   # delete a span
            text = text[:pos] + text[pos + rng.randint(1, 12):]
        elif kind < 0.55:                                       # insert a token
            text = text[:pos] + " " + rng.choice(TOKENS) + " " + text[pos:]
        elif kind < 0.7 and n:                                  # replace a span
            end = pos + rng.randint(1, 6)
            text = text[:pos] + rng.choice(TOKENS) + text[end:]
        elif kind < 0.85:                                       # duplicate or drop a line
            lines = text.split("\n")
            i = rng.randrange(len(lines))
            if rng.random() < 0.5:
                lines.insert(rng.randrange(len(lines) + 1), lines[i])
            else:
                del lines[i]
            text = "\n".join(lines)
        else:                                                   # swap two lines
            lines = text.split("\n")
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
    return text


class Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise Timeout()


def test_mutated_models_give_a_model_or_a_diagnostic(tmp_path):
    models = os.path.join(ACCEPTANCE, "models")
    for f in os.listdir(models):
        shutil.copy(os.path.join(models, f), tmp_path / f)
    data_files = {f: open(os.path.join(models, f)).read()
                  for f in ("patch.obj", "patch_regions.csv")}
    sources = []
    for d in (models, os.path.join(ACCEPTANCE, "errors")):
        for f in sorted(os.listdir(d)):
            if f.endswith(".dag"):
                sources.append(open(os.path.join(d, f)).read())
    sources.append(ARTICULATED)
    rng = random.Random(SEED)
    outcomes = {"model": 0, "diagnostic": 0}
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for case in range(CASES):
            text = mutate(rng, rng.choice(sources))
            path = tmp_path / "fuzz.dag"
            path.write_text(text)
            # Now and then the data files are mangled too (the models load them).
            for data in ("patch.obj", "patch_regions.csv"):
                original = data_files[data]
                (tmp_path / data).write_text(mutate(rng, original) if rng.random() < 0.08
                                             else original)
            SOURCES.texts.pop(str(path), None)
            signal.alarm(20)
            try:
                m = load_model(str(path))
                evaluate(m, [p.default for p in m.params], source_path=str(path))
                outcomes["model"] += 1
            except DagError as e:
                rendered = e.render()
                assert "error:" in rendered
                outcomes["diagnostic"] += 1
            except Timeout:
                pytest.fail(f"case {case} hangs:\n{text}")
            except Exception as e:   # noqa: BLE001 - any other exception is the bug we hunt
                pytest.fail(f"case {case} crashed with {type(e).__name__}: {e}\n---\n{text}")
            finally:
                signal.alarm(0)
    finally:
        signal.signal(signal.SIGALRM, old)
    # The mutations must exercise both outcomes, or the test proves little.
    assert outcomes["model"] > CASES // 40 and outcomes["diagnostic"] > CASES // 4, outcomes
