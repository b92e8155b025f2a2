"""The command line: dagc graph (formats, --collapse, --focus), --version, and evaluations
that fail: a located error naming the operation, never NaN in the JSON, no Python
warning."""
import json
import os
import re

import pytest

from helpers import ACCEPTANCE, ROOT, run_dagc, write
from test_articulated import HAND

FINGER = os.path.join(ACCEPTANCE, "models", "finger.dag")


@pytest.fixture
def hand(tmp_path):
    return write(tmp_path, HAND, "hand.dag")


def dot_nodes(text):
    return re.findall(r'^  n\d+ \[label="([^"]*)"', text, re.M)


def test_version():
    r = run_dagc("--version")
    assert r.returncode == 0 and re.fullmatch(r"dagc \S+\n", r.stdout), r.stdout


@pytest.mark.parametrize("out", ["hand.jpg", "hand", "hand.dot.txt"])
def test_graph_refuses_a_format_it_cannot_write(hand, tmp_path, out):
    path = tmp_path / out
    r = run_dagc("graph", hand, "-o", str(path))
    assert r.returncode == 2 and not path.exists()
    assert "dagc graph writes .dot, .gv, .svg, .png or .pdf files" in r.stderr


def test_graph_draws_every_node_or_one_circle_per_array(hand, tmp_path):
    full, small = tmp_path / "full.dot", tmp_path / "small.dot"
    assert run_dagc("graph", hand, "-o", str(full)).returncode == 0
    r = run_dagc("graph", hand, "-o", str(small), "--collapse")
    assert r.returncode == 0, r.stderr
    names = dot_nodes(full.read_text())
    assert "tip[1][2]" in names and "joint[0][1].y" in names and len(names) > 40
    groups = dot_nodes(small.read_text())
    assert sorted(groups) == sorted(["palm\\n(4 nodes)", "joint[*][*]\\n(36 nodes)",
                                     "tip[*][*]\\n(6 nodes)"])
    assert "linear x24, rotate x12" in small.read_text()
    assert 'label="raw[*] (6)"' in small.read_text()


def test_graph_focus_draws_a_neighbourhood(hand, tmp_path):
    out = tmp_path / "f.dot"
    r = run_dagc("graph", hand, "-o", str(out), "--focus", "tip[1][1]", "--depth", "1")
    assert r.returncode == 0, r.stderr
    names = set(dot_nodes(out.read_text()))
    # tip[1][1] = joint[1][1].at(0, 0.01, 0.004): it reads the joint's o, y and z (x has
    # weight 0); nothing reads it.
    assert names == {"tip[1][1]", "joint[1][1].o", "joint[1][1].y", "joint[1][1].z"}
    r = run_dagc("graph", hand, "-o", str(out), "--focus", "tip[1][7]")
    assert r.returncode == 2
    assert "no node 'tip[1][7]'; did you mean 'tip[1][0]'?" in r.stderr


def test_graph_renders_with_graphviz(tmp_path):
    out = tmp_path / "finger.svg"
    r = run_dagc("graph", FINGER, "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_text().lstrip().startswith("<?xml")


def test_a_large_model_gets_a_hint(tmp_path):
    path = write(tmp_path, "model big;\nnode n[300];\nfor i in 0..300 { n[i] = fixed(i, 0, 0); }\n")
    r = run_dagc("graph", path, "-o", str(tmp_path / "b.dot"))
    assert r.returncode == 0 and "--collapse" in r.stderr and "--focus" in r.stderr


SINGULAR = """
model sing;
param s : global = 1;
param big : global = 1;
ghost o = fixed(0, 0, 0);
node a = o + (sqrt(s), 0, 0);
node b = o + (big * big * big, 0, 0);
node c = rotate(fixed(1, 0, 0), axis: (s - 1, 0, 0), angle: 1);
"""


@pytest.mark.parametrize("sets,where,words", [
    (["s=-0.5"], 6, ["'a' cannot be evaluated", "s=-0.5", "sqrt(-0.5) is not a real number"]),
    (["s=0"], 6, ["'a'", "sqrt(0) has no finite derivative"]),
    (["big=1e200"], 7, ["'b'", "1e+200 * 1e+200 is not finite"]),
    (["s=1"], 8, ["'c'", "rotation axis has zero length"]),
])
def test_a_failed_evaluation_names_the_operation(tmp_path, sets, where, words):
    path = write(tmp_path, SINGULAR)
    args = ["eval", path] + [a for s in sets for a in ("--set", s)]
    if sets == ["s=1"]:
        args = ["eval", path]
    r = run_dagc(*args)
    assert r.returncode == 1, r.stdout
    assert r.stdout == ""                       # no JSON, so no NaN or Infinity in it
    assert "Warning" not in r.stderr and "Traceback" not in r.stderr
    first = r.stderr.splitlines()[0]
    assert re.match(rf".*m\.dag:{where}:\d+: error: ", first), r.stderr
    for w in words:
        assert w in first, r.stderr


def test_the_defaults_evaluate_and_the_json_is_strict(tmp_path):
    path = write(tmp_path, SINGULAR.replace("axis: (s - 1, 0, 0)", "axis: (s, 0, 0)"))
    r = run_dagc("eval", path)
    assert r.returncode == 0, r.stderr
    json.loads(r.stdout, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))


FRONT_END = ["ast", "parser", "frontend", "sema", "scopes", "expressions", "algebra",
             "builtins", "nodes", "irbuild", "values", "data", "diagnostics", "ir", "deps"]


def test_dagc_check_loads_only_the_front_end(tmp_path):
    # The front end never imports the back end (nor jinja2, nor numpy): `dagc check` is
    # the front end alone.
    import subprocess
    import sys
    code = ("import sys\n"
            "from dagc.cli import main\n"
            f"rc = main(['check', '-q', {os.path.join(ACCEPTANCE, 'models', 'pose_patch.dag')!r}])\n"
            "loaded = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('dagc', 'jinja2', 'numpy'))\n"
            "print(rc, ' '.join(loaded))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    rc, loaded = r.stdout.split(" ", 1)
    assert rc == "0", r.stderr
    loaded = loaded.split()
    assert not [m for m in loaded if m.startswith(("dagc.backend", "jinja2", "numpy"))], loaded
    assert {f"dagc.{m}" for m in FRONT_END} >= set(loaded) - {"dagc", "dagc.cli", "dagc.outputs"}, loaded


def test_front_end_modules_import_no_back_end():
    import ast as pyast
    for m in FRONT_END:
        tree = pyast.parse(open(os.path.join(ROOT, "dagc", f"{m}.py")).read())
        for node in pyast.walk(tree):
            if isinstance(node, pyast.ImportFrom):
                assert "backend" not in (node.module or ""), (m, node.module)
                assert not any("backend" in a.name for a in node.names), m
            elif isinstance(node, pyast.Import):
                assert not any(a.name.split(".")[0] in ("jinja2", "numpy") or
                               "backend" in a.name for a in node.names), m


def test_python_m_dagc_checks_with_the_front_end_alone():
    # The command of issue 10, as a user would time it: `python -X importtime -m dagc
    # check` imports neither the back end nor jinja2 nor numpy.
    import subprocess
    import sys
    model = os.path.join(ACCEPTANCE, "models", "pose_patch.dag")
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "dagc", "check", model],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.startswith(f"{model}: ok ("), r.stdout + r.stderr
    imported = [line.rsplit("|", 1)[1].strip() for line in r.stderr.splitlines()
                if line.startswith("import time:") and "|" in line]
    assert "dagc.frontend" in imported and "dagc.cli" in imported, imported
    assert not [m for m in imported if m.split(".")[0] in ("jinja2", "numpy") or
                m.startswith("dagc.backend")], imported


@pytest.mark.parametrize("argv,words", [
    (["eval", "--bogus", "m.dag"], "unrecognized arguments: --bogus"),
    ([], "required: COMMAND"),
    (["eval"], "required: model ('dagc eval --help' shows the usage)"),
    (["eval", "m.dag", "--set"], "--set needs a value ('dagc eval --help' shows"),
    (["eval", "m.dag", "--bogus"], "unrecognized arguments: --bogus ('dagc eval --help'"),
    (["nonsense", "m.dag"], "invalid choice: 'nonsense'"),
    (["compile", "m.dag", "-o", "out", "--stream-bytes", "many"], "invalid int value"),
])
def test_usage_mistakes_are_one_line_and_exit_2(argv, words):
    r = run_dagc(*argv)
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.splitlines()) == 1, r.stderr
    assert r.stderr.startswith("dagc: error: ") and words in r.stderr, r.stderr


def test_a_model_file_that_cannot_be_read(tmp_path):
    (tmp_path / "dir.dag").mkdir()
    (tmp_path / "latin1.dag").write_bytes(b"model m; // caf\xe9\n")
    for name, reason in (("missing.dag", "no such file"), ("dir.dag", "it is a directory"),
                         ("latin1.dag", "it is not UTF-8 text")):
        path = str(tmp_path / name)
        r = run_dagc("check", path)
        assert r.returncode == 1 and r.stdout == ""
        assert r.stderr == f"{path}: error: cannot read '{path}': {reason}\n", r.stderr


def test_process_wide_switches_only_in_the_command_line_entry_point():
    # gc.disable, the recursion limit, os._exit and the warnings filter change the whole
    # process: only dagc/cli.py (main, run) may set them, never a library module.
    switch = re.compile(r"\bgc\.(disable|enable|freeze)\(|setrecursionlimit\(|os\._exit\(|"
                        r"warnings\.(simplefilter|filterwarnings)\(")
    found = {}
    for dirpath, _, filenames in os.walk(os.path.join(ROOT, "dagc")):
        for f in filenames:
            if f.endswith(".py"):
                path = os.path.join(dirpath, f)
                hits = switch.findall(open(path, encoding="utf-8").read())
                if hits:
                    found[os.path.relpath(path, ROOT)] = len(hits)
    assert set(found) == {os.path.join("dagc", "cli.py")}, found
