"""Constant frames fold (issue 25): a turn of a rigid frame about its own axis by a
constant angle is a constant combination of the frame's points, so a URDF-style chain of
offsets and constant turns compiles to the model written with worked-out axis points;
point mappings of constant points are constants. Positions are checked against rotation
matrices worked out here with numpy."""
import math
import re
import os

import numpy as np
import pytest

from dagc.evaluate import evaluate
from dagc.frontend import load_model

from helpers import check_fd, defaults, kinds, model_from, rot, run_dagc

BENCH = os.path.join(os.path.dirname(__file__), "..", "bench", "articulated")


def test_urdf_arm_compiles_to_the_hand_tuned_model():
    nat = load_model(os.path.join(BENCH, "arm_urdf.dag"))
    tuned = load_model(os.path.join(BENCH, "arm_tuned.dag"))
    std = load_model(os.path.join(BENCH, "arm_std.dag"))
    # two rotations per joint (its x and y axis points), nothing for the constant turns
    assert kinds(nat) == kinds(tuned) == kinds(std) == \
        {"fixed": 4, "linear": 397, "rotate": 14}
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = list(rng.uniform(-1.7, -0.1, 7))
        pn, jn = evaluate(nat, q)
        for other in (tuned, std):
            pt, jt = evaluate(other, q)
            assert np.max(np.abs(pn - pt)) < 1e-14
            assert np.max(np.abs(jn - jt)) < 1e-14


CHAIN = """
    model chain;
    param q : global = 0.4;
    frame base = frame(origin: (0.1, 0.2, 0.3));
    frame j = base.child(0.5, 0, 0.2).rotate_z(0.3).rotate_y(-1.1).rotate_x(pi / 2)
                  .rotate_z(q);
    node p = j.at(0.2, -0.1, 0.3);
    """


def chain_expect(q):
    R = rot((0, 0, 1), 0.3) @ rot((0, 1, 0), -1.1) @ rot((1, 0, 0), math.pi / 2) \
        @ rot((0, 0, 1), q)
    return np.array([0.1, 0.2, 0.3]) + np.array([0.5, 0, 0.2]) + R @ [0.2, -0.1, 0.3]


def test_constant_turns_fold_and_compose(tmp_path):
    m = model_from(tmp_path, CHAIN)
    assert kinds(m).get("rotate") == 2          # only the turn by q
    for q in (0.4, -2.0):
        pos, _ = evaluate(m, [q])
        assert np.allclose(pos[0], chain_expect(q), atol=1e-15, rtol=0)
    check_fd(m, [0.4])


def test_quarter_turns_are_exact(tmp_path):
    m = model_from(tmp_path, """
        model quarter;
        param q : global = 0;
        frame f = frame(origin: (0, 0, 0)).rotate_x(pi / 2).rotate_z(-pi / 2);
        node p = f.at(1, 2, 3) + q * (0, 0, 0.5);
        """)
    assert kinds(m) == {"fixed": 4, "add_vector": 1}     # f's points, and p
    pos, _ = evaluate(m, [0])
    # Rx(pi/2) Rz(-pi/2) (1, 2, 3) exactly, with no 6e-17 residues of cos(pi/2)
    assert list(pos[0]) == [2.0, -3.0, -1.0]


def test_zero_turns_cost_nothing(tmp_path):
    m = model_from(tmp_path, """
        model zero;
        param q : global = 0.2;
        frame f = frame(origin: (0, 0, 0)).child(1, 0, 0).rotate_z(0).rotate_y(0).rotate_x(0)
                  .rotate_x(q);
        node p = f.at(0, 1, 0);
        """)
    assert kinds(m).get("rotate") == 2


def test_a_frame_not_known_rigid_turns_as_written(tmp_path):
    # a stretched frame: a turn about its own axis is not a combination of its points
    m = model_from(tmp_path, """
        model stretched;
        param q : global = 0;
        frame f = frame(origin: (0, 0, 0), x: (2, 0, 0), y: (0, 1, 0), z: (0, 0, 1));
        frame g = f.rotate_z(pi / 2);
        node p = g.at(1, 0, 0) + q * (1, 0, 0);
        """)
    pos, _ = evaluate(m, [0])
    assert np.allclose(pos[0], [0, 2, 0], atol=1e-15)


def test_a_frame_a_layer_moves_is_not_assumed_rigid(tmp_path):
    m = model_from(tmp_path, """
        model layered;
        param s : global = 2;
        frame f = frame(origin: (0, 0, 0));
        frame g = f.child(0, 0, 0).rotate_z(pi / 2);
        node p = g.at(1, 0, 0);
        layer stretch { f = affine(f, mat3((s, 0, 0), (0, 1, 0), (0, 0, 1)), (0, 0, 0)); }
        """)
    pos, _ = evaluate(m, [2])
    # the layer stretches f's x axis to (2, 0, 0); g's x point is that point turned
    assert np.allclose(pos[0], [0, 2, 0], atol=1e-15)


def test_a_transformed_frame_stays_rigid(tmp_path):
    m = model_from(tmp_path, """
        model posed;
        param rot[4] : global = (1, 0, 0, 0);
        frame f = transform(frame(origin: (0, 0, 0)),
                            rotation: rotation(quat(rot[0], rot[1], rot[2], rot[3])));
        frame g = f.rotate_y(0.7);
        node p = g.at(1, 0, 0);
        """)
    assert "rotate" not in kinds(m)
    q = [0.9, 0.1, -0.3, 0.2]
    pos, _ = evaluate(m, q)
    w, x, y, z = np.array(q) / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    assert np.allclose(pos[0], R @ rot((0, 1, 0), 0.7) @ [1, 0, 0], atol=1e-14)
    check_fd(m, q)


def test_constant_vector_algebra_is_compile_time(tmp_path):
    m = model_from(tmp_path, """
        model consts;
        let v = rotation(axis: (1, 0, 0), angle: pi / 2) * (0, 1, 0);
        let w = rotate((1, 0, 0), axis: (0, 0, 1), angle: pi / 2, center: (1, 1, 0));
        node p = if v.z == 1 and v.y == 0 and w.x == 2 and w.y == 1 { fixed(1, 2, 3) }
                 else { fixed(0, 0, 0) };
        """)
    pos, _ = evaluate(m, [])
    assert list(pos[0]) == [1.0, 2.0, 3.0]
    assert kinds(m) == {"fixed": 1}


def test_a_constant_zero_axis_is_reported(tmp_path):
    from dagc.diagnostics import DagError
    with pytest.raises(DagError, match="rotation axis has zero length"):
        model_from(tmp_path, """
            model bad;
            node p = rotate((1, 0, 0), axis: (0, 0, 0), angle: 1);
            """)


def test_an_array_parameter_has_bounds_per_element(tmp_path):
    m = model_from(tmp_path, """
        model limits;
        param q[3] : global = (0, 0.5, -1) in [(-1, 0, -2), 2];
        node p = fixed(0, 0, 0) + q[0] * (1, 0, 0) + q[1] * (0, 1, 0) + q[2] * (0, 0, 1);
        """)
    assert [(p.lo, p.hi) for p in m.params] == [(-1, 2), (0, 2), (-2, 2)]


@pytest.mark.parametrize("decl,message", [
    ("param q[3] : global = (0, 0.5, 1) in [(-1, 0, -2), (1, 2, 0)];",
     "the default 1 of 'q[2]' is outside its bounds [-2, 0]"),
    ("param q[3] : global = 0 in [(-1, 0), 1];", "'q' has 3 elements but this bound has 2"),
    ("param q[3] : global = 0 in [(-1, 0, 2), 1];",
     "the lower bound 2 of 'q[2]' is above the upper bound 1"),
])
def test_per_element_bounds_are_checked(tmp_path, decl, message):
    from dagc.diagnostics import DagError
    with pytest.raises(DagError, match=re.escape(message)):
        model_from(tmp_path, f"model bad;\n{decl}\nnode p = fixed(0, 0, 0) + q[0] * (1, 0, 0);\n")


def test_nested_comprehensions_flatten_left_to_right(tmp_path):
    m = model_from(tmp_path, """
        model nested;
        let pts = [(i, j, 0) for i in 0..2 if i < 5 for j in 0..3 if j != 1];
        node p[4];
        for k, v in pts { p[k] = fixed(v.x, v.y, 7); }
        """)
    pos, _ = evaluate(m, [])
    assert pos.tolist() == [[0, 0, 7], [0, 2, 7], [1, 0, 7], [1, 2, 7]]


def test_urdf_origin_and_revolute_joint(tmp_path):
    m = model_from(tmp_path, """
        model urdf;
        param q : global = 0.4;
        frame base = frame(origin: (0.1, 0.2, 0.3));
        frame j = base.origin((0.5, 0, 0.2), (pi / 2, -1.1, 0.3)).revolute((0, 0, 1), q);
        frame k = j.revolute((1, 1, 0), q);
        frame n = j.revolute((0, 2, 2), 0.3);
        node p = j.at(0.2, -0.1, 0.3);
        node r = k.at(0.2, -0.1, 0.3);
        node s = n.at(0.2, -0.1, 0.3);
        """)
    # j: two rotations (its turn about its own z); k: three (an axis of none of j's
    # axes moves all three axis points); n: none (a constant turn of a rigid frame)
    assert kinds(m)["rotate"] == 5
    pos, _ = evaluate(m, [0.4])
    R0 = rot((0, 0, 1), 0.3) @ rot((0, 1, 0), -1.1) @ rot((1, 0, 0), math.pi / 2)
    o = np.array([0.6, 0.2, 0.5])
    c = np.array([0.2, -0.1, 0.3])
    Rj = R0 @ rot((0, 0, 1), 0.4)
    assert np.allclose(pos[0], o + Rj @ c, atol=1e-15, rtol=0)
    assert np.allclose(pos[1], o + Rj @ rot((1, 1, 0), 0.4) @ c, atol=1e-15, rtol=0)
    assert np.allclose(pos[2], o + Rj @ rot((0, 1, 1), 0.3) @ c, atol=1e-15, rtol=0)
    check_fd(m, [0.4])


def test_a_function_body_may_be_a_block_of_lets(tmp_path):
    m = model_from(tmp_path, """
        model block;
        param q : global = 0.4;
        fn joint(parent, d, a) {
          let base = parent.child(0, d, 0);
          let turned = base.rotate_x(a);
          turned
        }
        frame palm = frame(origin: (0, 0, 0));
        frame j = joint(palm, 0.1, q);
        node p = j.at(0, 0.02, 0);
        """)
    pos, _ = evaluate(m, [0.4])
    assert np.allclose(pos[0], [0, 0.1 + 0.02 * math.cos(0.4), 0.02 * math.sin(0.4)],
                       atol=1e-16, rtol=0)


def test_a_misspelt_name_in_a_block_body_is_reported(tmp_path):
    from dagc.diagnostics import DagError
    with pytest.raises(DagError, match="unknown name 'tunred'"):
        model_from(tmp_path, """
            model block;
            fn f(a) { let turned = a + 1; tunred }
            node p = fixed(0, 0, 0);
            """)
