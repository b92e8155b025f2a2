"""import dagc: a compiled model against the reference evaluator, its arguments'
checks, the cache, and the interpreted DAG (spec/python.md)."""

import json
import os
import shutil
import subprocess
import sys
import threading

import numpy as np
import pytest

import dagc
from dagc import pymodel
from dagc.evaluate import evaluate as reference_evaluate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ERRORS = os.path.normpath(os.path.join(ROOT, "..", "shared", "acceptance", "errors"))


def random_q(model, rng):
    """Parameters drawn inside the bounds (±1 where unbounded) around the defaults."""
    lo = np.where(np.isfinite(model.lower), model.lower, model.defaults - 1)
    hi = np.where(np.isfinite(model.upper), model.upper, model.defaults + 1)
    return rng.uniform(lo, hi)


def test_description_is_the_front_ends(pose_patch, pose_patch_ir):
    m, ir = pose_patch, pose_patch_ir
    assert m.name == "pose_patch" and m.compiled
    assert [p.name for p in m.params] == [p.name for p in ir.params]
    assert [p.kind for p in m.params] == [p.kind for p in ir.params]
    assert [p.description for p in m.params] == [p.description for p in ir.params]
    assert list(m.defaults) == [p.default for p in ir.params]
    assert [p.lower for p in m.params] == [-np.inf if p.lo is None else p.lo for p in ir.params]
    assert m.num_nodes == len(ir.outputs)
    assert m.node_names == [ir.nodes[k].name for k in ir.outputs]
    assert m.triangles.shape == (len(ir.triangles), 3)
    assert m.triangles.tolist() == [list(t) for t in ir.triangles]
    assert m.landmarks == {l.name: l.node for l in ir.landmarks}
    assert {k: v.tolist() for k, v in m.lods.items()} == {l.name: l.nodes for l in ir.lods}


def test_evaluate_equals_the_reference_evaluator(pose_patch, pose_patch_ir):
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = random_q(pose_patch, rng)
        p, J = pose_patch.evaluate(q)
        rp, rj = reference_evaluate(pose_patch_ir, list(q))
        n, P = pose_patch.num_nodes, pose_patch.num_params
        assert p.shape == (n, 3) and J.shape == (n, 3, P)
        assert p.dtype == np.float64 and J.dtype == np.float64
        np.testing.assert_allclose(p, np.reshape(rp, (n, 3)), rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, np.reshape(rj, (n, 3, P)), rtol=0, atol=1e-12)


def test_positions_only(pose_patch):
    q = random_q(pose_patch, np.random.default_rng(2))
    p, J = pose_patch.evaluate(q, jacobian=False)
    assert J is None
    np.testing.assert_array_equal(p, pose_patch.evaluate(q)[0])


def test_batch_equals_one_at_a_time_on_any_number_of_threads(pose_patch):
    Q = np.array([random_q(pose_patch, np.random.default_rng(s)) for s in range(7)])
    P, J = pose_patch.evaluate(Q)
    n, k = pose_patch.num_nodes, pose_patch.num_params
    assert P.shape == (7, n, 3) and J.shape == (7, n, 3, k)
    for i, q in enumerate(Q):
        p1, j1 = pose_patch.evaluate(q)
        np.testing.assert_array_equal(P[i], p1)
        np.testing.assert_array_equal(J[i], j1)
    for threads in (1, 2, 3, 16):
        P2, J2 = pose_patch.evaluate(Q, threads=threads)
        np.testing.assert_array_equal(P2, P)
        np.testing.assert_array_equal(J2, J)
    P0, J0 = pose_patch.evaluate(np.empty((0, k)))
    assert P0.shape == (0, n, 3) and J0.shape == (0, n, 3, k)


def test_out_is_written_in_place(pose_patch):
    q = random_q(pose_patch, np.random.default_rng(3))
    n, k = pose_patch.num_nodes, pose_patch.num_params
    p = np.full((n, 3), np.nan)
    J = np.full((n, 3, k), np.nan)
    rp, rj = pose_patch.evaluate(q, out=(p, J))
    assert rp is p and rj is J
    np.testing.assert_array_equal(p, pose_patch.evaluate(q)[0])
    np.testing.assert_array_equal(J, pose_patch.evaluate(q)[1])
    # Either may be left to allocate.
    p2 = np.full((n, 3), np.nan)
    rp2, rj2 = pose_patch.evaluate(q, out=(p2, None))
    assert rp2 is p2 and rj2.shape == (n, 3, k)
    PB = np.full((2, n, 3), np.nan)
    rpb, _ = pose_patch.evaluate(np.stack([q, q]), out=(PB, None))
    assert rpb is PB and not np.isnan(PB).any()


def test_parameters_as_lists_and_integers(pose_patch):
    q = [int(v) for v in pose_patch.defaults]
    np.testing.assert_array_equal(pose_patch.evaluate(q)[0],
                                  pose_patch.evaluate(pose_patch.defaults)[0])


@pytest.mark.parametrize("q, message", [
    (np.zeros(3), r"q has shape \(3,\); pose_patch has 9 parameters: expected \(9,\) or \(B, 9\)"),
    (np.zeros((2, 3, 9)), r"q has shape \(2, 3, 9\)"),
    (np.zeros(9, dtype=complex), r"q: expected real numbers \(float64\), got an array of dtype complex128"),
    (["a"] * 9, r"q: expected real numbers"),
])
def test_wrong_parameters_are_value_errors(pose_patch, q, message):
    with pytest.raises(ValueError, match=message):
        pose_patch.evaluate(q)


def test_non_finite_parameters_name_the_parameter(pose_patch):
    q = pose_patch.defaults.copy()
    q[2] = np.nan
    with pytest.raises(ValueError, match=r"q\[2\] \(rot\[0\]\) is nan: parameters must be finite"):
        pose_patch.evaluate(q)
    Q = np.stack([pose_patch.defaults] * 3)
    Q[1, 8] = np.inf
    with pytest.raises(ValueError, match=r"q\[1, 8\] \(t\[2\]\) is infinite"):
        pose_patch.evaluate(Q)


def test_wrong_outputs_are_value_errors(pose_patch):
    q = pose_patch.defaults
    n, k = pose_patch.num_nodes, pose_patch.num_params
    J = np.empty((n, 3, k))
    cases = [
        ((np.empty((n, 3), dtype=np.float32), J), r"out\[0\] \(positions\): expected dtype float64, got float32"),
        ((np.empty((n + 1, 3)), J), rf"out\[0\] \(positions\): expected shape \({n}, 3\), got \({n + 1}, 3\)"),
        ((np.empty((3, n)).T, J), r"out\[0\] \(positions\): expected a C-contiguous array"),
        (([0.0] * (3 * n), J), r"out\[0\] \(positions\): expected a numpy array of shape \(\d+, 3\), got list"),
        ((np.empty((n, 3)), np.empty((n, 3, k + 1))), r"out\[1\] \(jacobian\): expected shape"),
        ((np.empty((n, 3)),), r"out: expected a tuple \(positions, jacobian\)"),
    ]
    ro = np.empty((n, 3))
    ro.flags.writeable = False
    cases.append(((ro, J), r"out\[0\] \(positions\): the array is read-only"))
    for out, message in cases:
        with pytest.raises(ValueError, match=message):
            pose_patch.evaluate(q, out=out)


def test_jacobian_sparse_is_the_dense_jacobian_in_csr(pose_patch):
    from scipy import sparse
    q = random_q(pose_patch, np.random.default_rng(4))
    S = pose_patch.jacobian_sparse(q)
    assert sparse.issparse(S) and S.format == "csr"
    n, k = pose_patch.num_nodes, pose_patch.num_params
    assert S.shape == (3 * n, k)
    np.testing.assert_array_equal(S.toarray(), pose_patch.evaluate(q)[1].reshape(3 * n, k))
    indptr, indices = pose_patch.jacobian_pattern
    assert S.nnz == len(indices) == indptr[-1]


def test_sparse_values_batched_and_in_place(pose_patch):
    Q = np.array([random_q(pose_patch, np.random.default_rng(s)) for s in range(3)])
    indptr, indices = pose_patch.jacobian_pattern
    n, k = pose_patch.num_nodes, pose_patch.num_params
    V = np.full((3, len(indices)), np.nan)
    P, values = pose_patch.evaluate_sparse_values(Q, out=(None, V))
    assert values is V and P.shape == (3, n, 3)
    rows = np.repeat(np.arange(3 * n), np.diff(indptr))
    for i, q in enumerate(Q):
        dense = pose_patch.evaluate(q)[1].reshape(3 * n, k)
        np.testing.assert_array_equal(V[i], dense[rows, indices])
        assert np.count_nonzero(dense) == np.count_nonzero(dense[rows, indices])


def test_prepared_evaluation_equals_evaluate(pose_patch, face):
    for m in (pose_patch, face):
        rng = np.random.default_rng(5)
        q_static = random_q(m, rng)
        state = m.prepare(q_static)
        q = random_q(m, rng)
        static = m.params_of_kind("static")
        q_full = q.copy()
        q_full[static] = q_static[static]
        p, J = m.evaluate_prepared(state, q)
        rp, rj = m.evaluate(q_full)
        np.testing.assert_allclose(p, rp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, rj, rtol=0, atol=1e-12)
        PB, JB = m.evaluate_prepared(state, np.stack([q, q]), threads=2)
        np.testing.assert_array_equal(PB[1], p)
    with pytest.raises(ValueError, match="prepared by another model"):
        face.evaluate_prepared(pose_patch.prepare(pose_patch.defaults), face.defaults)


def test_lod_rows_are_the_lods_nodes(face):
    q = random_q(face, np.random.default_rng(6))
    p, J = face.evaluate(q)
    nodes = face.lods["coarse"]
    lp, lj = face.evaluate_lod("coarse", q)
    np.testing.assert_allclose(lp, p[nodes], rtol=0, atol=1e-12)
    np.testing.assert_allclose(lj, J[nodes], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="no lod 'fine'"):
        face.evaluate_lod("fine", q)


def test_evaluation_releases_the_gil(face):
    # While a batch runs, another Python thread keeps counting, which it can only do
    # while the GIL is free: with the GIL held it would get one switch interval
    # (0.1 ms, a few thousand counts) at most, between reading the counter and the call.
    Q = np.stack([face.defaults] * 400)
    count = [0]
    done = threading.Event()

    def counter():
        while not done.is_set():
            count[0] += 1

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    t = threading.Thread(target=counter)
    t.start()
    try:
        while count[0] == 0:
            pass
        before = count[0]
        face.evaluate(Q, threads=1)
        during = count[0] - before
    finally:
        done.set()
        t.join()
        sys.setswitchinterval(old)
    assert during > 20000


def test_a_model_with_errors_raises_the_compilers_diagnostics(cache, tmp_path):
    src = os.path.join(ERRORS, "unknown_name.dag")
    with pytest.raises(dagc.CompileError) as e:
        dagc.load(src, cache=cache)
    text = str(e.value)
    expected = subprocess.run([os.path.join(ROOT, ".venv", "bin", "dagc"), "check", src],
                              capture_output=True, text=True).stderr.strip()
    assert ": error: " in text and text.strip() == expected
    with pytest.raises(dagc.CompileError, match="cannot read the file"):
        dagc.load(tmp_path / "missing.dag", cache=cache)


def test_a_cached_load_runs_no_compiler_and_a_changed_input_rebuilds(pose_patch_dir,
                                                                     tmp_path, monkeypatch):
    cache = str(tmp_path / "cache")
    d = tmp_path / "m"
    shutil.copytree(pose_patch_dir, d)
    first = dagc.load(d / "pose_patch.dag", cache=cache)   # the same content: cached
    built = []
    real_build = pymodel._build

    def counting_build(*args, **kwargs):
        built.append(args[1])
        return real_build(*args, **kwargs)

    monkeypatch.setattr(pymodel, "_build", counting_build)
    monkeypatch.setattr(pymodel, "_front_end", lambda *a: pytest.fail("front end ran"))
    again = dagc.load(d / "pose_patch.dag", cache=cache)
    np.testing.assert_array_equal(again.evaluate(again.defaults)[0],
                                  first.evaluate(first.defaults)[0])
    assert built == []
    # A data file (the region weights) changes: generated again, and the result moves.
    monkeypatch.undo()
    monkeypatch.setattr(pymodel, "_build", counting_build)
    text = (d / "patch_regions.csv").read_text()
    lines = text.splitlines()
    header = lines[0].split(",")
    col = header.index("brow")
    rows = [l.split(",") for l in lines[1:]]
    for r in rows:
        r[col] = "1"
    (d / "patch_regions.csv").write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    changed = dagc.load(d / "pose_patch.dag", cache=cache)
    assert len(built) == 1
    q = changed.defaults.copy()
    q[changed.param_index("brow")] = 1.0
    assert not np.allclose(changed.evaluate(q)[0], first.evaluate(q)[0])


def test_load_ir_is_the_interpreted_dag(pose_patch, pose_patch_dir, tmp_path):
    ir_path = tmp_path / "pose_patch.json"
    subprocess.run([os.path.join(ROOT, ".venv", "bin", "dagc"), "ir",
                    str(pose_patch_dir / "pose_patch.dag"), "-o", str(ir_path)], check=True)
    for m in (dagc.load_ir(ir_path), dagc.load_ir(pose_patch_dir / "pose_patch.dag")):
        assert not m.compiled
        assert [p.description for p in m.params] == [p.description for p in pose_patch.params]
        q = random_q(m, np.random.default_rng(7))
        p, J = m.evaluate(q)
        cp, cj = pose_patch.evaluate(q)
        np.testing.assert_allclose(p, cp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, cj, rtol=0, atol=1e-12)
        P, _ = m.evaluate(np.stack([q, q]), threads=2)
        np.testing.assert_array_equal(P[1], p)
        S = m.jacobian_sparse(q)
        np.testing.assert_allclose(S.toarray(), J.reshape(S.shape), rtol=0, atol=1e-12)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"model": "x"}))
    with pytest.raises(ValueError, match="bad.json"):
        dagc.load_ir(bad)


def test_the_cache_key_covers_every_source_of_the_generated_code():
    from dagc.cli import dagc_sources
    files = set(pymodel.dagc_files())
    assert set(dagc_sources()) <= files
    assert os.path.join(pymodel.NATIVE_DIR, "model_shim.cc") in files
    assert os.path.join(pymodel.NATIVE_DIR, "model_abi.h") in files


def test_concurrent_loads_of_one_model_build_it_once(pose_patch_dir, tmp_path):
    code = ("import sys, dagc; dagc.load(sys.argv[1], cache=sys.argv[2], verbose=True)")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(pose_patch_dir / "pose_patch.dag"),
                               str(tmp_path / "cache")], stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    logs = [p.communicate(timeout=300)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), logs
    assert sum(log.count(": built in ") for log in logs) == 1, logs
