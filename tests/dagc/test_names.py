"""`dagc names`: what a build system needs to know of model files, from dagc itself."""
import os

from helpers import run_dagc, write


def test_models_and_parts(tmp_path):
    model = write(tmp_path, """\
        // A model whose name is not on the first line.
        model pose_patch_v2;
        node a = fixed(0, 0, 0);
        """, "m.dag")
    part = write(tmp_path, """\
        // model commented_out;
        /* model in_a_block; */
        node b = fixed(1, 0, 0);
        """, "part.dag")
    r = run_dagc("names", model, part)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        f"pose_patch_v2\tPosePatchV2\tpose_patch_v2.h\tpose_patch_v2.cc\t{model}",
        f"-\t-\t-\t-\t{part}",
    ]


def test_the_files_are_those_compile_writes(tmp_path):
    model = write(tmp_path, "model two_words;\nparam s : static = 1;\n"
                            "node o = fixed(0, 0, 0);\nnode a = o + s * (1, 0, 0);\n", "x.dag")
    r = run_dagc("names", model)
    assert r.returncode == 0, r.stderr
    name, struct, header, source, path = r.stdout.rstrip("\n").split("\t")
    out = tmp_path / "out"
    c = run_dagc("compile", model, "-o", str(out))
    assert c.returncode == 0, c.stderr
    assert sorted(os.listdir(out)) == sorted([header, source])
    assert f"struct {struct} {{" in (out / header).read_text()
    assert path == model and name == "two_words"


def test_errors_are_diagnostics_and_nothing_is_printed(tmp_path):
    good = write(tmp_path, "model fine;\n", "good.dag")
    bad = write(tmp_path, "model Bad_Name;\n", "bad.dag")
    broken = write(tmp_path, "model broken\nnode a = fixed(0, 0, 0);\n", "broken.dag")
    r = run_dagc("names", good, bad, broken, str(tmp_path / "missing.dag"))
    assert r.returncode == 1
    assert r.stdout == ""
    assert "Traceback" not in r.stderr
    assert f"{bad}:1:7: error: the model name 'Bad_Name' must be snake_case" in r.stderr
    assert f"{broken}:2:1: error:" in r.stderr
    assert "missing.dag" in r.stderr and "cannot read" in r.stderr
    assert run_dagc("names").returncode == 2  # a usage error: no file
