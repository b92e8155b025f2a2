"""Every bad model of the acceptance set, and more: a located diagnostic, exit 1, no traceback."""
import os
import re

import pytest

from helpers import ACCEPTANCE, run_dagc, write

ERRORS = os.path.join(ACCEPTANCE, "errors")
BAD = sorted(f for f in os.listdir(ERRORS) if f.endswith(".dag"))


def expectation(path):
    first = open(path).readline()
    m = re.match(r"//\s*expect:\s*(.*)", first)
    assert m, f"{path} has no expect line"
    parts = m.group(1).split()
    line = col = None
    if parts and re.fullmatch(r"\d+(:\d+)?", parts[0]):
        lc = parts.pop(0).split(":")
        line = int(lc[0])
        col = int(lc[1]) if len(lc) > 1 else None
    return line, col, parts


def check_diagnostic(stderr, path, line, col, words):
    assert "Traceback" not in stderr
    pat = re.compile(r"^(.*?):(\d+):(\d+): error: (.*)$", re.M)
    found = [(f, int(l), int(c), msg) for f, l, c, msg in pat.findall(stderr)]
    assert found, stderr
    for f, l, c, msg in found:
        if os.path.basename(f) != os.path.basename(path):
            continue
        if line is not None and l != line:
            continue
        if col is not None and c != col:
            continue
        if all(w.lower() in msg.lower() for w in words):
            return msg
    raise AssertionError(f"no error at {line}:{col} with {words} in:\n{stderr}")


@pytest.mark.parametrize("name", BAD)
def test_acceptance_error(name):
    path = os.path.join(ERRORS, name)
    line, col, words = expectation(path)
    for command in ("check", "eval", "ir"):
        r = run_dagc(command, path)
        assert r.returncode == 1, (command, r.stdout, r.stderr)
        assert r.stdout == ""
        check_diagnostic(r.stderr, path, line, col, words)


def test_diagnostic_shows_source_line_and_caret():
    r = run_dagc("check", os.path.join(ERRORS, "unknown_name.dag"))
    lines = r.stderr.splitlines()
    i = next(k for k, l in enumerate(lines) if "error:" in l)
    assert lines[i + 1] == "node a = o + (1 + widht) * (1, 0, 0);"
    assert lines[i + 2] == " " * 18 + "^~~~~"


def test_redefinition_points_at_both_places():
    r = run_dagc("check", os.path.join(ERRORS, "redefined.dag"))
    assert re.search(r"redefined\.dag:5:1: error: .*already defined", r.stderr)
    assert re.search(r"redefined\.dag:4:1: note: first defined here", r.stderr)


def test_cycle_lists_the_whole_path():
    r = run_dagc("check", os.path.join(ERRORS, "cycle.dag"))
    assert "alpha -> beta -> gamma -> alpha" in r.stderr


BAD_SNIPPETS = [
    # (source, line, col, words)
    ("model m;\nnode a = fixed(0, 0, 0)\n", 2, 24, ["expected ';'", "end of file"]),
    ("model PosePatch;\n", 1, 7, ["snake_case"]),
    ("model m;\nnode c[4] = fixed(0, 0, 0);\nc[0] = fixed(1, 0, 0);\n", 2, 13,
     ["without a value"]),
    ("model m;\nnode a = 1 + ;\n", 2, 14, ["expected an expression", "';'"]),
    ("model m;\nparam s : dynamic = 0;\n", 2, 11, ["'dynamic'", "'global'", "'local'", "'static'"]),
    ("model m;\nlayer x {\n", 2, None, ["'}'", "never closed"]),
    ("model m;\n/* never closed\n", 2, 1, ["comment"]),
    ('model m;\nmesh f = obj("a.obj);\n', 2, 14, ["string"]),
    ("model m;\nnode a = fixed(0, 0, 0);\nnode b = a + (1, 0);\n", 3, 14, ["tuple of 2"]),
    ("model m;\nnode a = fixed(0, 0, 0);\nnode b = rotate(a, axis: (0,0,1));\n", 3, 10, ["angle"]),
    ("model m;\nnode a = fixed(0, 0, 0);\nnode b = rotate(a, axes: (0,0,1), angle: 1);\n", 3, 20,
     ["axis"]),
    ("model m;\nparam s : local = 0;\nnode a = fixed(s, 0, 0);\n", 3, 16, ["compile-time"]),
    ("model m;\nparam s : local = 2 in [0, 1];\n", 2, 19, ["outside", "bounds"]),
    ("model m;\nnode a = fixed(0, 0, 0);\nnode b = a / 0;\n", 3, 10, ["division by zero"]),
    ("model m;\nnode a = fixed(sqrt(-1), 0, 0);\n", 2, 16, ["sqrt"]),
    ("model m;\nnode layer = fixed(0, 0, 0);\n", 2, 6, ["reserved"]),
    ("model m;\nnode c[2];\nc[0] = fixed(0,0,0);\n", 2, 6, ["c[1]", "never defined"]),
    ("model m;\nghost g = fixed(0, 0, 0);\nlandmark l = g;\n", 3, 14, ["ghost"]),
    ("model m;\nnode a = fixed(0, 0, 0);\nlod x = [a, 3];\n", 3, 9, ["normal nodes"]),
    ("model m;\nnode a = fixed(0, 0, 0);\nif 1 { }\n", 3, 4, ["true or false"]),
    ("model m;\nnode a = fixed(0, 0, 0);\ntriangle a, a, a;\n", 3, 13, ["twice"]),
    ('model m;\nimport "m.dag";\nnode a = fixed(0,0,0);\n', 2, 8, ["import cycle"]),
    ('model m;\nweights w = csv("none.csv", column: "x");\n', 2, 17, ["none.csv"]),
    ("model m;\nfor i in 0..2 {\n  node n = fixed(i, 0, 0);\n}\n", 3, 8, ["inside a loop", "array"]),
    ("model m;\nlet a = b;\nlet b = a;\nnode n = fixed(a, 0, 0);\n", None, None, ["itself"]),
]


@pytest.mark.parametrize("src,line,col,words", BAD_SNIPPETS)
def test_more_errors(tmp_path, src, line, col, words):
    path = write(tmp_path, src)
    r = run_dagc("check", path)
    assert r.returncode == 1, r.stdout
    check_diagnostic(r.stderr, path, line, col, words)


def test_several_independent_errors_are_all_reported(tmp_path):
    path = write(tmp_path, """\
        model m;
        param s : local = 0;
        ghost o = fixed(0, 0, 0);
        node a = o + (1 + widht) * (1, 0, 0);
        node b = rotate(s, axis: (0, 0, 1), angle: 0.5);
        node c = o + (0, 0, 1);
        triangle a, o, c;
        """)
    r = run_dagc("check", path)
    assert r.returncode == 1
    errors = re.findall(r"^.*?:(\d+):(\d+): error:", r.stderr, re.M)
    assert [(int(l), int(c)) for l, c in errors] == [(4, 19), (5, 17), (7, 13)]
    assert "3 errors" in r.stderr


def test_errors_in_imported_files_show_the_import_chain(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "inner.dag").write_text("ghost g = fixed(0, 0, nope);\n")
    (tmp_path / "parts" / "outer.dag").write_text('import "inner.dag";\n')
    path = write(tmp_path, 'model m;\nimport "parts/outer.dag";\nnode a = g + (1, 0, 0);\n')
    r = run_dagc("check", path)
    assert r.returncode == 1
    assert re.search(r"inner\.dag:1:23: error: unknown name 'nope'", r.stderr)
    assert re.search(r"m\.dag:2:1: note: in the file imported from here", r.stderr)
    assert re.search(r"outer\.dag:1:1: note: in the file imported from here", r.stderr)


def test_errors_in_data_files_name_path_line_and_reason(tmp_path):
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 zz\nf 1 2 3\n")
    path = write(tmp_path, 'model m;\nmesh f = obj("bad.obj");\n')
    r = run_dagc("check", path)
    assert r.returncode == 1
    assert re.search(r"bad\.obj:3:1: error: coordinate 'zz' is not a number", r.stderr)
    assert re.search(r"m\.dag:2:14: note: loaded here", r.stderr)
    (tmp_path / "w.csv").write_text("index,brow\n0,0.5\nx,1\n")
    path = write(tmp_path, 'model m;\nweights w = csv("w.csv", column: "brow");\n')
    r = run_dagc("check", path)
    assert re.search(r"w\.csv:3:1: error: index 'x' is not a number", r.stderr)
    path = write(tmp_path, 'model m;\nweights w = csv("w.csv", column: "jaw");\n')
    r = run_dagc("check", path)
    assert re.search(r"m\.dag:2:34: error: .*no column 'jaw'", r.stderr)
    (tmp_path / "empty.obj").write_text("# nothing\n")
    path = write(tmp_path, 'model m;\nmesh f = obj("empty.obj");\n')
    r = run_dagc("check", path)
    assert re.search(r"m\.dag:2:14: error: .*empty", r.stderr)


def test_no_output_file_is_half_written(tmp_path):
    out = tmp_path / "out.json"
    r = run_dagc("ir", os.path.join(ERRORS, "cycle.dag"), "-o", str(out))
    assert r.returncode == 1 and not out.exists()


def test_a_model_named_like_a_cpp_keyword_compiles(tmp_path):
    # The language asks for snake_case only; C++ names come from it in CamelCase (the back
    # end's rule), and 'class' makes class.h and struct Class.
    path = write(tmp_path, "model class;\nnode a = fixed(0, 0, 0);\n")
    r = run_dagc("compile", path, "-o", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    assert "struct Class {" in (tmp_path / "out" / "class.h").read_text()


@pytest.mark.parametrize("src,line,col,message", [
    ("let a = 1 < 2 < 3;\n", 2, 15,
     "comparisons cannot be chained: write 'a < b and b < c' instead of 'a < b < c'"),
    ("let a = 1 == 2 != 3;\n", 2, 16,
     "comparisons cannot be chained: write 'a != b and b != c' instead of 'a != b != c'"),
    ("let a = [1 < 2, 3] < 3;\n", 2, 9, "'<' compares numbers, not an array"),
    ("let a = [1];\nnode n = fixed(0, 0, 0) + a;\n", 3, 10,
     "'+' cannot combine a vec3 and an array"),
    ("let a = [1];\nnode n[2];\na = fixed(0, 0, 0);\n", 4, 1,
     "cannot assign to 'a': it is a let, not a node"),
    # Issue 13's examples: a quad with three corners, a duplicate made in a loop.
    ("node a = fixed(0, 0, 0);\nnode b = fixed(1, 0, 0);\nnode c = fixed(0, 1, 0);\n"
     "quad a, b, c;\n", 5, 1, "a quad has four corners ('quad a, b, c, d;'), and this "
     "one has 3 (a triangle is 'triangle a, b, c;')"),
    ("node a = fixed(0, 0, 0);\nnode b = fixed(1, 0, 0);\nnode c = fixed(0, 1, 0);\n"
     "node d = fixed(1, 1, 0);\ntriangle a, b, c, d;\n", 6, 1, "a triangle has three "
     "corners ('triangle a, b, c;'), and this one has 4 (four corners make a 'quad a, b, "
     "c, d;')"),
    ("node d[2];\nfor i in 0..2 {\n  for j in 0..2 { d[i] = fixed(i, j, 0); }\n}\n", 4, 19,
     "'d[0]' is already defined (here i = 0, j = 1); outside a layer a node is defined "
     "once"),
])
def test_messages_say_the_rule_in_english(tmp_path, src, line, col, message):
    path = write(tmp_path, "model m;\n" + src)
    r = run_dagc("check", path)
    assert r.returncode == 1
    assert f"m.dag:{line}:{col}: error: {message}\n" in r.stderr, r.stderr


def test_the_first_definition_made_in_a_loop_names_its_values(tmp_path):
    path = write(tmp_path, "model m;\nnode d[2];\nfor i in 0..2 {\n"
                           "  for j in 0..2 { d[i] = fixed(i, j, 0); }\n}\n")
    r = run_dagc("check", path)
    assert "m.dag:4:19: note: first defined here (i = 0, j = 0)\n" in r.stderr, r.stderr


def test_an_unknown_csv_column_gets_a_did_you_mean(tmp_path):
    (tmp_path / "r.csv").write_text("index,brow,jaw\n0,1,0\n")
    path = write(tmp_path, 'model m;\nweights w = csv("r.csv", column: "borw");\n')
    r = run_dagc("check", path)
    assert r.returncode == 1
    assert (f"m.dag:2:34: error: '{tmp_path / 'r.csv'}' has no column 'borw'; did you "
            "mean 'brow'?\n" in r.stderr), r.stderr
    path = write(tmp_path, 'model m;\nweights w = csv("r.csv", column: "zzzzzz");\n')
    assert "has no column 'zzzzzz' (its columns: 'index', 'brow', 'jaw')" in run_dagc(
        "check", path).stderr
