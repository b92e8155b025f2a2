"""`--set` is one language (spec/cli.md#--set): dagc and the C++ programs (dag-eval,
dag-render) read the same settings into the same parameter vector, and refuse the same
bad ones with the same message and exit status 2."""
import json
import os
import subprocess

import pytest

from dagc.settings import SettingError, apply_settings, closest, edit_distance, groups

from helpers import ROOT, run_dagc, write

DAG_EVAL = os.path.join(ROOT, "build", "bin", "dag-eval")
DAG_RENDER = os.path.join(ROOT, "build", "bin", "dag-render")

MODEL = """
model settings;
param width   : static = 1 in [0.5, 2] "edge";
param raw[3]  : global = 100 in [0, 255];
param rot[4]  : global = (1, 0, 0, 0);
param jaw     : local = 0;
ghost o = fixed(0, 0, 0);
node a = o + (width + raw[0] + raw[1] + raw[2] + jaw) * (1, 0, 0)
           + (rot[0] + rot[1] + rot[2] + rot[3]) * (0, 1, 0);
node b = o + (0, 0, 1);
lod front = [a];
lod back = [b];
"""

GOOD = [
    [],
    ["width=2"],
    ["raw=7"],                                  # every element of an array
    ["raw=7", "raw[1]=8.5"],                    # in order: the later wins
    [" jaw = -1e-3 "],                          # spaces around name and value
    ["rot[3]=.5", "width=0.5", "rot[0]=+2.", "jaw=1E2"],
]

BAD = [
    "width",                 # no '='
    "=1",
    "width=",
    "width=abc",
    "width=1x",
    "width=0x10",            # hexadecimal is not a decimal number
    "width=nan",
    "width=-inf",
    "width=Infinity",
    "width=1e400",           # overflows
    "width=3",               # outside [0.5, 2]
    "raw=300",               # outside [0, 255], named by its first element
    "widht=1",               # did you mean
    "rwa=1",
    "raw[7]=1",              # the array's range
    "zzzzzz=1",              # no near name: the parameters, arrays folded
    "jaw[0]=1",
]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("settings")
    dag = write(d, MODEL, "settings.dag")
    ir = str(d / "settings.json")
    r = run_dagc("ir", dag, "-o", ir)
    assert r.returncode == 0, r.stderr
    return dag, ir


def dagc_eval(dag, sets, lod=None):
    args = ["eval", dag] + [a for s in sets for a in ("--set", s)]
    if lod:
        args += ["--lod", lod]
    return run_dagc(*args)


def cxx_eval(ir, sets, lod=None):
    args = [DAG_EVAL, "--model", ir] + [a for s in sets for a in ("--set", s)]
    if lod:
        args += ["--lod", lod]
    return subprocess.run(args, capture_output=True, text=True)


def message(stderr, prog):
    line = stderr.strip().splitlines()[-1]
    for prefix in (f"{prog}: error: ", f"{prog}: "):
        if line.startswith(prefix):
            return line[len(prefix):]
    raise AssertionError(stderr)


@pytest.mark.parametrize("sets", GOOD, ids=lambda s: " ".join(s) or "defaults")
def test_the_same_settings_give_the_same_q(files, sets):
    dag, ir = files
    py, cc = dagc_eval(dag, sets), cxx_eval(ir, sets)
    assert py.returncode == 0 and cc.returncode == 0, py.stderr + cc.stderr
    assert json.loads(py.stdout)["q"] == json.loads(cc.stdout)["q"]


def test_what_the_good_settings_set(files):
    dag, _ = files
    q = json.loads(dagc_eval(dag, GOOD[3]).stdout)["q"]
    assert q == [1, 7, 8.5, 7, 1, 0, 0, 0, 0]
    q = json.loads(dagc_eval(dag, GOOD[5]).stdout)["q"]
    assert q == [0.5, 100, 100, 100, 2, 0, 0, 0.5, 100]


@pytest.mark.parametrize("bad", BAD)
def test_the_same_bad_settings_give_the_same_message_and_exit_2(files, bad):
    dag, ir = files
    py, cc = dagc_eval(dag, [bad]), cxx_eval(ir, [bad])
    assert py.returncode == 2 and cc.returncode == 2, (py.stderr, cc.stderr)
    assert py.stdout == "" and cc.stdout == ""
    assert message(py.stderr, "dagc") == message(cc.stderr, "dag-eval")
    assert "Traceback" not in py.stderr


def test_the_messages_say_what_is_wrong(files):
    dag, _ = files
    want = {
        "width": "--set width: expected NAME=VALUE",
        "width=nan": "--set width=nan: 'nan' is not a finite number",
        "width=1x": "--set width=1x: '1x' is not a number",
        "width=3": "--set width=3: 3 is outside the bounds [0.5, 2] of 'width'",
        "raw=300": "--set raw=300: 300 is outside the bounds [0, 255] of 'raw[0]'",
        "widht=1": "--set widht=1: the model has no parameter 'widht'; did you mean "
                   "'width'?",
        "raw[7]=1": "--set raw[7]=1: the model has no parameter 'raw[7]' ('raw' has 3 "
                    "elements: raw[0] .. raw[2])",
        "zzzzzz=1": "--set zzzzzz=1: the model has no parameter 'zzzzzz' (its parameters: "
                    "width, raw[3], rot[4], jaw)",
    }
    for bad, text in want.items():
        assert message(dagc_eval(dag, [bad]).stderr, "dagc") == text


def test_lods_the_same_way(files):
    dag, ir = files
    for lod in ("fornt", "nope"):
        py, cc = dagc_eval(dag, [], lod), cxx_eval(ir, [], lod)
        assert py.returncode == 2 and cc.returncode == 2
        assert message(py.stderr, "dagc") == message(cc.stderr, "dag-eval")
    assert message(dagc_eval(dag, [], "fornt").stderr, "dagc") == \
        "--lod fornt: the model has no lod 'fornt'; did you mean 'front'?"
    assert message(dagc_eval(dag, [], "nope").stderr, "dagc") == \
        "--lod nope: the model has no lod 'nope' (its lods: front, back)"


def test_dag_render_reads_settings_the_same_way(files, tmp_path):
    _, ir = files
    out = str(tmp_path / "x.png")
    r = subprocess.run([DAG_RENDER, "--model", ir, "--output", out, "--set", "raw=300"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and not os.path.exists(out)
    assert message(r.stderr, "dag-render") == message(
        dagc_eval(files[0], ["raw=300"]).stderr, "dagc")
    r = subprocess.run([DAG_RENDER, "--model", ir, "--output", out, "--set", "raw=7"],
                       capture_output=True, text=True)
    assert r.returncode == 0 and os.path.exists(out), r.stderr


def test_helpers():
    assert edit_distance("kitten", "sitting") == 3
    assert edit_distance("ab", "ba") == 1
    assert closest("gian", ["gain", "raw"]) == "gain"
    assert closest("x", ["y"]) == "y"                  # one letter may change
    assert closest("abcdef", ["uvwxyz"]) is None
    assert groups(["a", "r[0]", "r[1]", "b"]) == ["a", "r[2]", "b"]


class P:
    def __init__(self, name, default=0.0, lo=None, hi=None):
        self.name, self.default, self.lo, self.hi = name, default, lo, hi


def test_apply_settings_directly():
    params = [P("s", 1.0, 0.0, 2.0), P("v[0]"), P("v[1]")]
    assert apply_settings(params, ["v=3", "s=2"]) == [2.0, 3.0, 3.0]
    with pytest.raises(SettingError):
        apply_settings(params, ["s=2.5"])


def run_program(*args):
    return subprocess.run(list(args), capture_output=True, text=True)


@pytest.mark.parametrize("program,args,words", [
    (DAG_EVAL, ["--bogus"], "dag-eval: error: unknown option '--bogus' (dag-eval --help shows the usage)"),
    (DAG_EVAL, ["--model"], "dag-eval: error: --model needs a value (dag-eval --help"),
    (DAG_EVAL, [], "dag-eval: error: --model is required"),
    (DAG_EVAL, ["--model", "fcae"], "dag-eval: error: --model fcae: no model 'fcae' is compiled "
                                    "in; did you mean 'face'?"),
    (DAG_EVAL, ["--model", "zzzzzzzz"], "no model 'zzzzzzzz' is compiled in (compiled in: "),
    (DAG_RENDER, ["--model", "face", "--output", "OUT.jpgx"],
     "OUT.jpgx: no image format has this extension (.png, .jpg"),
    (DAG_RENDER, ["--model", "face", "--output", "OUT"], "no image format has this extension"),
    (DAG_RENDER, ["--model", "face", "--output", "OUT.png", "--yaw", "0x10"],
     "dag-render: error: --yaw wants degrees"),
    (DAG_RENDER, ["--model", "face", "--output", "OUT.png", "--pitch", "nan"],
     "dag-render: error: --pitch wants degrees"),
    (DAG_RENDER, ["--model", "face", "--output", "OUT.png", "--set", "jaw=inf"],
     "dag-render: error: --set jaw=inf: 'inf' is not a finite number"),
    (DAG_RENDER, ["--model", "face", "--output", "OUT.png", "--lod"],
     "dag-render: error: --lod needs a value"),
])
def test_usage_mistakes_of_the_cxx_programs_are_one_line_exit_2(tmp_path, program, args,
                                                                 words):
    args = [str(tmp_path / a) if a.startswith("OUT") else a for a in args]
    r = run_program(program, *args)
    assert r.returncode == 2 and r.stdout == "", r.stderr
    assert len(r.stderr.splitlines()) == 1 and words in r.stderr, r.stderr
    assert os.listdir(tmp_path) == []              # nothing written


def test_help_is_the_usage_on_standard_output():
    for program in (DAG_EVAL, DAG_RENDER):
        r = run_program(program, "--help")
        assert r.returncode == 0 and r.stdout.startswith("usage: ") and r.stderr == ""
