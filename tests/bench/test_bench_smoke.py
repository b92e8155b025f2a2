"""The benchmark's smoke run (tests/bench/run --smoke): the face model, a 1k-node grid and
models/hand through dagc, the interpreted DAG, the hand-written code and the store bound,
and the order study on the grid (the interpreted DAG in a topological order, dagc's code
without its schedule pass). Checks the results' schema and that every evaluator agrees
with dagc's Evaluate, and on the hand with the interpreted DAG; and SymForce's leaves
chained by hand (variant per_frame) on the hand, in the bench's own venv (installed
here when it is missing)."""
import json
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
RUN = os.path.join(HERE, "run")
KEYS = {"run", "model", "nodes", "tool", "variant", "generate_s", "lines", "compile_s",
        "eval_us_median", "eval_us_min", "eval_us_max", "max_rel_diff"}
TOOLS = {"dagc", "interpreted", "ceres_autodiff", "symforce", "casadi", "hand",
         "store_bound"}


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    if not os.path.exists(os.path.join(ROOT, "build", "lib", "libdag_core.a")):
        pytest.fail("the runtime library is not built: run tools/setup (the test command "
                    "does) before the tests")
    out = tmp_path_factory.mktemp("bench")
    proc = subprocess.run([RUN, "--smoke", "--out", str(out)], capture_output=True,
                          text=True, timeout=600)
    # exit status 1: some rows failed (their status says why; the tests below look)
    assert proc.returncode in (0, 1), proc.stdout[-3000:] + proc.stderr[-3000:]
    with open(out / "results.json") as f:
        data = json.load(f)
    assert (proc.returncode == 0) == all(r["status"] not in ("mismatch", "error")
                                         for r in data["runs"]), proc.stdout[-3000:]
    return out, data


def test_schema(smoke):
    out, data = smoke
    assert {"cpu", "cores", "compiler", "flags"} <= set(data["machine"])
    assert data["runs"]
    for r in data["runs"]:
        assert KEYS <= set(r), r
        assert r["tool"] in TOOLS
        if r["tool"] == "dagc":
            assert r["variant"] in ("dense", "sparse", "staged", "unscheduled")
        assert r["model"] in ("face", "hand") or r["model"].startswith("grid_")
    assert len({r["run"] for r in data["runs"]}) == 1
    assert set(data["machines"]) == {data["run"]}
    assert (out / "results.md").exists()


def test_every_tool_ran_on_both_models(smoke):
    _, data = smoke
    for model in ("face", "grid_1000", "hand"):
        got = {(r["tool"], r["variant"]) for r in data["runs"]
               if r["model"] == model and r["eval_us_median"] is not None}
        for want in (("dagc", "dense"), ("dagc", "sparse"), ("interpreted", "dense"),
                     ("hand", "dense"), ("store_bound", "dense")):
            assert want in got, (model, want, got)
    got = {(r["tool"], r["variant"]) for r in data["runs"] if r["model"] == "grid_1000"}
    assert {("interpreted", "ondemand"), ("interpreted", "topological"),
            ("dagc", "unscheduled")} <= got


def test_the_generated_code_reports_its_size_and_compile(smoke):
    _, data = smoke
    for r in data["runs"]:
        if r["tool"] == "dagc" and r["variant"] == "dense":
            assert r["lines"] > 0 and r["bytes"] > r["lines"], r
            assert r["compile_maxrss_mb"] > 0, r


def test_values_agree_and_times_are_figures(smoke):
    _, data = smoke
    for r in data["runs"]:
        assert r["eval_us_min"] <= r["eval_us_median"] <= r["eval_us_max"], r
        if r["model"] == "hand":
            continue  # below: against the interpreted DAG
        assert r["status"] == "ok", r
        if r["tool"] != "store_bound":
            assert r["max_rel_diff"] is not None and r["max_rel_diff"] <= 1e-9, r
    face = [r for r in data["runs"] if r["model"] == "face" and r["tool"] == "dagc"]
    assert face[0]["generate_s"] > 0 and face[0]["compile_s"] > 0 and face[0]["lines"] > 0


def test_every_evaluator_is_timed_in_interleaved_rounds(smoke):
    # cpp/harness.cc: 7 rounds (A B C ... A B C ...), the figure the median of the
    # rounds' medians, their spread beside it; report.py flags a wide one
    out, data = smoke
    for r in data["runs"]:
        if r["eval_us_median"] is None:
            continue
        assert r["rounds"] == 7 and len(r["round_us"]) == 7, r
        rounds = sorted(r["round_us"])
        assert r["eval_us_median"] == pytest.approx(rounds[3], rel=1e-6), r
        assert r["spread"] == pytest.approx((rounds[-1] - rounds[0]) / rounds[3], rel=1e-6)
        assert r["eval_us_min"] <= rounds[0] and rounds[-1] <= r["eval_us_max"], r
    assert "±rounds" in (out / "results.md").read_text()


def test_the_hand_written_hand_agrees_with_the_interpreted_dag(smoke):
    # cpp/hand_hand.cc (models/hand's frames from its CSV files, derivatives by hand)
    # against the runtime's interpreted DAG of hand.dag: two evaluators that share no code
    _, data = smoke
    hand = [r for r in data["runs"] if r["model"] == "hand" and r["tool"] == "hand"]
    assert len(hand) == 1 and hand[0]["status"] in ("ok", "mismatch"), hand
    assert hand[0]["max_rel_diff_interpreted"] <= 1e-9, hand[0]


def test_dagc_agrees_with_the_interpreted_dag_on_the_hand(smoke):
    # every evaluator against dagc's Evaluate, at translations of metres: dagc's joints'
    # and pose's derivatives are built from the chain's offsets (lower.py, `framed`);
    # while they were differences of world positions this was 1.1e-8
    _, data = smoke
    rows = [r for r in data["runs"] if r["model"] == "hand" and r["tool"] != "store_bound"]
    assert rows
    for r in rows:
        assert r["status"] == "ok", r


sys.path.insert(0, HERE)
from bench import bench_venv as bench_venv_dir  # noqa: E402

BENCH_VENV_PYTHON = os.path.join(bench_venv_dir(), "bin", "python")


@pytest.fixture(scope="module")
def bench_venv():
    """The bench's venv (bench.bench_venv(): shared by every clone) with SymForce:
    installed by `tests/bench/run --install` (pinned
    in tools/bench-requirements.txt; about 45 s and 0.8 GB) when it is not there yet."""
    def has_symforce():
        return os.path.exists(BENCH_VENV_PYTHON) and subprocess.run(
            [BENCH_VENV_PYTHON, "-c", "import symforce.symbolic"],
            capture_output=True).returncode == 0
    if not has_symforce():
        proc = subprocess.run([RUN, "--install"], capture_output=True, text=True,
                              timeout=1200)
        assert proc.returncode == 0, proc.stderr[-3000:]
    assert has_symforce()
    return BENCH_VENV_PYTHON


def test_symforce_leaves_chained_by_hand_agree_with_the_interpreted_dag(bench_venv, tmp_path):
    # the variant per_frame: SymForce's generated functions of one frame and one point,
    # with their Jacobians, chained over models/hand's frames in C++
    # (cpp/symforce_frames_adapter.cc), against the runtime's interpreted DAG
    proc = subprocess.run(
        [os.path.join(ROOT, ".venv", "bin", "python"), os.path.join(HERE, "bench.py"),
         "--models", "hand", "--tools", "dagc,interpreted,symforce",
         "--symforce-jacobian", "per-frame", "--no-order-study", "--seconds", "0.1",
         "--vectors", "4", "--venv-python", bench_venv, "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode in (0, 1), proc.stdout[-3000:] + proc.stderr[-3000:]
    with open(tmp_path / "results.json") as f:
        rows = [r for r in json.load(f)["runs"] if r["tool"] == "symforce"]
    assert len(rows) == 1 and rows[0]["variant"] == "per_frame", rows
    r = rows[0]
    assert r["status"] in ("ok", "mismatch"), r   # mismatch: against dagc (see above)
    assert r["checked_vectors"] == 4, r
    assert r["max_rel_diff_interpreted"] <= 1e-9, r
    assert r["lines"] > 0 and r["handwritten_lines"] > 0, r
