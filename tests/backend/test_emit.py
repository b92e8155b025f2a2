"""Emission: determinism, escaping of everything from the model, valid C++ in the
corner cases, clang-format cleanliness."""

import os
import pathlib
import shutil
import subprocess

import pytest

import harness
from dagc import ir
from dagc.backend import EmitError, compile_model, generate, optimisation_stats
from randmodel import Builder, random_model

ROOT = pathlib.Path(__file__).resolve().parents[2]

ACCEPTANCE = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "..",
                                           "shared", "acceptance", "models"))
needs_cxx = pytest.mark.skipif(shutil.which(harness.CXX) is None, reason="no C++ compiler")


def acceptance_models():
    from dagc.frontend import load_model
    if not os.path.isdir(ACCEPTANCE):  # a failure, never a test with nothing to check
        raise FileNotFoundError(f"{ACCEPTANCE}: the acceptance models are missing")
    return [load_model(os.path.join(ACCEPTANCE, f)) for f in sorted(os.listdir(ACCEPTANCE))
            if f.endswith(".dag")]


def test_output_is_deterministic():
    for m in acceptance_models() + [random_model(5)]:
        a = generate(m).files
        b = generate(m).files
        assert a == b
        for text in a.values():
            # no absolute paths: neither the checkout's nor the acceptance inputs' folder
            root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
            assert os.path.dirname(root) + os.sep not in text and "/tmp/" not in text


def evil_model() -> ir.Model:
    b = Builder("evil")
    p = b.param('we"ird\\ */ name\n#include <x>', "local", 0.5)
    b.m.params[-1].description = "ends a comment */ then code; \n int x = 1; \\"
    g = b.node("g */ \\", ir.Dep("fixed", c=(1.0, 2.0, 3.0)))
    b.node('n"ode */\nstd::abort();', ir.Dep("add_vector", terms=((1.0, g),),
                                              vectors=((p, (1.0, 0.0, 0.0)),)), normal=True)
    b.node("if", ir.Dep("scale", p=g, s=p, center=(b.c(0.0), b.c(0.0), b.c(0.0))),
           normal=True)
    b.node("q", ir.Dep("linear", terms=((2.0, g),)), normal=True)
    m = b.finish()
    m.landmarks = [ir.Landmark('l"m\\', 0)]
    m.lods = [ir.Lod("sparse", [1]), ir.Lod("x\n*/", [0, 2])]
    return m


@needs_cxx
def test_model_strings_cannot_inject_code(tmp_path):
    m = evil_model()
    exe = harness.build(m, str(tmp_path))
    out = harness.run(exe, [[0.25]])[0]
    import numpy as np
    assert np.allclose(out["P"][0], [1.25, 2, 3, 0.25, 0.5, 0.75, 2, 4, 6])
    # The names come back intact through the string tables.
    probe = tmp_path / "probe.cc"
    probe.write_text('#include <cstdio>\n#include "evil.h"\nint main() {\n'
                     '  std::printf("%s|%s|%s|%s|%s", dag_models::Evil::kParamNames[0],\n'
                     '    dag_models::Evil::kNodeNames[0], dag_models::Evil::kLandmarkNames[0],\n'
                     '    dag_models::Evil::kLodNames[0], dag_models::Evil::kLodNames[1]);\n}\n')
    pexe = str(tmp_path / "probe")
    subprocess.run([harness.CXX, "-std=c++17", "-I", str(tmp_path), str(probe),
                    str(tmp_path / "evil.cc"), "-o", pexe], check=True)
    text = subprocess.run([pexe], capture_output=True).stdout.decode()
    assert text == '|'.join([m.params[0].name, m.nodes[1].name, 'l"m\\', "sparse", "x\n*/"])


def test_bad_namespace_and_model_name_are_rejected():
    m = random_model(1)
    with pytest.raises(EmitError):
        generate(m, namespace="a; int x")
    with pytest.raises(EmitError):
        generate(m, namespace="class")
    m.name = "bad name"
    with pytest.raises(EmitError):
        generate(m)


@needs_cxx
def test_empty_arrays_compile_standalone(tmp_path):
    """No params, no triangles, landmarks or lods: still valid C++17 on its own."""
    b = Builder("bare")
    b.node("a", ir.Dep("fixed", c=(1.0, 0.0, 0.0)), normal=True)
    m = b.finish()
    paths = compile_model(m, str(tmp_path), namespace="my::ns")
    cc = [p for p in paths if p.endswith(".cc")][0]
    for ndebug in ([], ["-DNDEBUG"]):        # the precondition checks compiled in or out
        subprocess.run([harness.CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic",
                        *ndebug, "-c", cc, "-o", str(tmp_path / "bare.o")], check=True)


@needs_cxx
def test_acceptance_models_compile_standalone(tmp_path):
    for m in acceptance_models():
        paths = compile_model(m, str(tmp_path))
        cc = [p for p in paths if p.endswith(".cc")][0]
        for ndebug in ([], ["-DNDEBUG"]):
            subprocess.run([harness.CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", *ndebug,
                            "-c", cc, "-o", str(tmp_path / (m.name + ".o"))], check=True)


def _clang_format(path):
    # tools/setup installs clang-format; without it the check would assert nothing.
    assert shutil.which("clang-format"), "clang-format is missing: run tools/setup"
    r = subprocess.run(["clang-format", "--style=Google", str(path)], capture_output=True,
                       text=True, check=True)
    return r.stdout


def test_generated_code_is_clang_format_clean(tmp_path):
    models = acceptance_models() + [random_model(2), random_model(4)]
    for m in models:
        for name, text in generate(m).files.items():
            p = tmp_path / name
            p.write_text(text)
            assert _clang_format(p) == text, f"{m.name}/{name} is not clang-format clean"


def test_checked_in_generated_code_is_clang_format_clean():
    # The code reviewers read in generated/ (the project's own models).
    files = sorted((ROOT / "generated").glob("*/*.[ch]*"))
    assert files, "no generated code found under generated/"
    for p in files:
        assert _clang_format(p) == p.read_text(), f"{p} is not clang-format clean"


def test_stats_report_optimisation():
    for m in acceptance_models():
        st = optimisation_stats(m)
        assert st["ops_after"] < st["ops_before"]
        assert st["jacobian_nonzeros"] <= 3 * len(m.outputs) * m.num_params


def test_every_block_names_its_source_line():
    models = acceptance_models()
    for m in models:
        text = generate(m).files[f"{m.name}.cc"]
        assert f"{m.name}.dag:" in text


PRECONDITIONS = r"""
#include <cstdio>
#include <cstring>
#include <memory>
#include "%(model)s.h"
using M = dag_models::%(struct)s;
int main(int argc, char** argv) {
  double q[M::kNumParams + 1] = {};
  static double pos[3 * M::kNumNodes], jac[3 * M::kNumNodes * M::kNumParams + 1];
  for (int i = 0; i < 3 * M::kNumNodes; ++i) pos[i] = 7.0;
  const char* what = argc > 1 ? argv[1] : "";
  if (!std::strcmp(what, "lod")) M::EvaluateLod(M::kNumLods, q, pos, jac);
  if (!std::strcmp(what, "negative-lod")) M::EvaluateLod(-1, q, pos, jac);
  if (!std::strcmp(what, "positions")) M::Evaluate(q, nullptr, jac);
  if (!std::strcmp(what, "sparse-positions")) M::EvaluateSparse(q, nullptr, nullptr);
  if (!std::strcmp(what, "prepare")) M::Prepare(q, nullptr);
  if (!std::strcmp(what, "unprepared")) {
    // A Prepared that Prepare has not filled holds zeros: defined, in bounds.
    auto prepared = std::make_unique<M::Prepared>();
    for (double v : prepared->values) if (v != 0.0) return 3;
    M::EvaluatePrepared(*prepared, q, pos, jac);
    return 0;
  }
  for (int i = 0; i < 3 * M::kNumNodes; ++i) if (pos[i] != 7.0) return 4;  // untouched
  return 0;
}
"""


@needs_cxx
def test_preconditions_are_checked_in_debug_builds(tmp_path):
    """A lod out of range or a null required pointer stops a debug build with an
    assert naming the function; with NDEBUG a bad lod writes nothing. A default
    Prepared is zeros of kPreparedSize (no out-of-bounds read under ASan)."""
    m = random_model(0)          # static parameters, lods
    assert any(p.kind == "static" for p in m.params) and m.lods
    paths = compile_model(m, str(tmp_path))
    cc = [p for p in paths if p.endswith(".cc")][0]
    probe = tmp_path / "probe.cc"
    probe.write_text(PRECONDITIONS % {"model": m.name, "struct": harness.camel_case(m.name)})
    debug, release = str(tmp_path / "debug"), str(tmp_path / "release")
    base = [harness.CXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path),
            str(probe), cc]
    subprocess.run(base + ["-O1", "-g", "-fsanitize=address,undefined", "-o", debug],
                   check=True)
    subprocess.run(base + ["-O2", "-DNDEBUG", "-o", release], check=True)
    for what, message in (("lod", "EvaluateLod: lod out of range"),
                          ("negative-lod", "EvaluateLod: lod out of range"),
                          ("positions", "Evaluate: positions is null"),
                          ("sparse-positions", "EvaluateSparse: positions is null"),
                          ("prepare", "Prepare: prepared is null")):
        r = subprocess.run([debug, what], capture_output=True, text=True)
        assert r.returncode != 0 and message in r.stderr, (what, r.returncode, r.stderr)
    for what in ("lod", "negative-lod"):
        assert subprocess.run([release, what]).returncode == 0, what
    r = subprocess.run([debug, "unprepared"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_generated_code_is_a_function_of_the_ir_alone(tmp_path, monkeypatch):
    """The comments quote the .dag lines from the IR (ir.Model.lines): compiling the IR's
    JSON elsewhere, with no source file in reach, gives the same files."""
    import json
    from dagc.frontend import load_model
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    models = [load_model(os.path.join(root, "models", "face", "face.dag"))]
    models += acceptance_models()
    monkeypatch.chdir(tmp_path)
    for m in models:
        assert m.lines, m.name
        again = ir.Model.from_json(json.loads(m.dumps()))
        assert generate(again).files == generate(m).files, m.name
    text = generate(models[0]).files["face.cc"]
    assert "// face.dag:170  face[i] = face[i] + (brow * w) * brow_lift;" in text
