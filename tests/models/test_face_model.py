"""The face model's behaviour through the reference evaluator: each local parameter moves
only its region, the pose is rigid, the Jacobian matches finite differences, the lod
evaluates its own nodes."""
import csv
import os

import numpy as np
import pytest

from dagc.evaluate import evaluate
from dagc.frontend import load_model

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FACE = os.path.join(ROOT, "models", "face")


@pytest.fixture(scope="module")
def face():
    return load_model(os.path.join(FACE, "face.dag"))


def regions():
    cols = {}
    with open(os.path.join(FACE, "face_regions.csv")) as f:
        for row in csv.DictReader(f):
            for k, v in row.items():
                if k != "index" and v not in ("", None) and float(v) != 0.0:
                    cols.setdefault(k, set()).add(int(row["index"]))
    return cols


def q_of(m, **values):
    q = np.array([p.default for p in m.params])
    for k, v in values.items():
        q[m.param_index(k)] = v
    return q


def test_parameters_as_in_the_paper(face):
    kinds = {}
    for p in face.params:
        kinds.setdefault(p.kind, []).append(p.name)
        assert p.lo is not None and p.hi is not None and p.lo <= p.default <= p.hi, p.name
        assert p.description, p.name
    assert kinds["global"] == ["rot[0]", "rot[1]", "rot[2]", "rot[3]", "t[0]", "t[1]", "t[2]"]
    assert kinds["local"] == ["brow", "smile_left", "smile_right", "jaw"]
    assert {"face_width", "face_height", "nose_length", "eye_spacing", "jaw_width"} <= set(kinds["static"])
    names = {l.name for l in face.landmarks}
    assert {"nose_tip", "right_eye_outer", "left_eye_outer", "mouth_right", "mouth_left",
            "chin"} <= names
    assert [l.name for l in face.lods] == ["coarse"]
    assert 100 <= len(face.lods[0].nodes) <= 500


@pytest.mark.parametrize("param,column,value", [
    ("brow", "brow", 1.0), ("brow", "brow", -1.0),
    ("smile_left", "mouth_left", 1.0), ("smile_right", "mouth_right", -0.8),
    ("jaw", "jaw", 1.0),
])
def test_local_parameters_move_only_their_region(face, param, column, value):
    rest, _ = evaluate(face, q_of(face))
    moved, _ = evaluate(face, q_of(face, **{param: value}))
    region = regions()[column]
    d = np.linalg.norm(moved - rest, axis=1)
    outside = [i for i in range(len(rest)) if i not in region]
    assert np.max(d[outside]) <= 1e-12
    assert np.max(d[sorted(region)]) > 1.0       # and the region does move, by mm


def test_brows_rise_and_jaw_lowers_chin_leaving_upper_face_still(face):
    lm = {l.name: l.node for l in face.landmarks}
    rest, _ = evaluate(face, q_of(face))
    up, _ = evaluate(face, q_of(face, brow=0.5))
    for b in ("left_brow", "right_brow"):
        assert up[lm[b], 1] > rest[lm[b], 1] + 1.0
    jaw, _ = evaluate(face, q_of(face, jaw=0.5))
    assert jaw[lm["chin"], 1] < rest[lm["chin"], 1] - 3.0
    upper = rest[:, 1] > rest[lm["nose_tip"], 1]
    assert np.max(np.abs(jaw[upper] - rest[upper])) <= 1e-12


def test_pose_moves_every_node_rigidly(face):
    rng = np.random.default_rng(3)
    rest, _ = evaluate(face, q_of(face))
    quat = rng.normal(size=4)
    posed, _ = evaluate(face, q_of(face, **{"rot[0]": quat[0], "rot[1]": quat[1],
                                            "rot[2]": quat[2], "rot[3]": quat[3],
                                            "t[0]": 12.0, "t[1]": -30.0, "t[2]": 500.0}))
    idx = rng.choice(len(rest), size=200, replace=False)
    a = rest[idx][:, None, :] - rest[idx][None, :, :]
    b = posed[idx][:, None, :] - posed[idx][None, :, :]
    assert np.allclose(np.linalg.norm(a, axis=2), np.linalg.norm(b, axis=2), atol=1e-9)
    # orientation is kept too (a rotation, not a reflection)
    c0 = np.cross(rest[idx[1]] - rest[idx[0]], rest[idx[2]] - rest[idx[0]])
    c1 = np.cross(posed[idx[1]] - posed[idx[0]], posed[idx[2]] - posed[idx[0]])
    assert np.isclose(np.linalg.norm(c0), np.linalg.norm(c1))


def test_jacobian_matches_finite_differences_inside_the_bounds(face):
    rng = np.random.default_rng(11)
    for _ in range(1):
        q = np.array([rng.uniform(p.lo, p.hi) for p in face.params])
        _, jac = evaluate(face, q)
        h = 1e-6
        for j in range(len(q)):
            a, b = q.copy(), q.copy()
            a[j] += h
            b[j] -= h
            fd = (evaluate(face, a)[0] - evaluate(face, b)[0]).reshape(-1) / (2 * h)
            scale = np.maximum(1.0, np.abs(fd))
            assert np.max(np.abs(jac[:, j] - fd) / scale) < 1e-6, face.params[j].name


def test_lod_evaluates_its_own_nodes(face):
    q = q_of(face, jaw=0.3, brow=-0.2)
    full_p, full_j = evaluate(face, q)
    lod = face.lods[0]
    p, j = evaluate(face, q, "coarse")
    assert np.array_equal(p, full_p[lod.nodes])
    rows = [3 * n + a for n in lod.nodes for a in range(3)]
    assert np.array_equal(j, full_j[rows])
