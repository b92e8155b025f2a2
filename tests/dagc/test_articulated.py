"""The constructs articulated models need: frame arrays and multi-dimensional arrays,
functions, constants and conditional expressions, rotating a frame about its own axis, and
what a `let` of a frame costs. Positions are checked against chains of rotation matrices
worked out here with numpy, Jacobians against central finite differences."""
import json
import math

import numpy as np
import pytest

from dagc.evaluate import evaluate

from helpers import check_fd, defaults, kinds, model_from, rot, run_dagc, write
from test_errors import check_diagnostic


HAND = """
    model hand;
    param raw[6]    : global = 100 in [0, 255];
    param gain[6]   : static = 0.01;
    param offset[6] : static = 40;
    let seg = [0.045, 0.028, 0.02];
    fn angle(k) = gain[k] * (raw[k] - offset[k]);
    frame palm = frame(origin: (0, 0, 0));
    frame joint[2][3];
    node tip[2][3];
    for f in 0..2 {
      for k in 0..3 {
        let base = if k == 0 { palm.child(0.02 * f, 0.09, 0) }
                   else { joint[f][k - 1].child(0, seg[k - 1], 0) };
        joint[f][k] = base.rotate_x(angle(3 * f + k));
        tip[f][k] = joint[f][k].at(0, 0.01, 0.004);
      }
    }
    """


def test_frame_arrays_in_loops_chain_like_matrices(tmp_path):
    m = model_from(tmp_path, HAND)
    q = defaults(m)
    q[m.param_index("raw[1]")] = 170
    q[m.param_index("raw[5]")] = 10
    pos, _ = evaluate(m, q)
    raw = np.array(q[:6])
    angles = 0.01 * (raw - 40)
    seg = [0.045, 0.028, 0.02]
    expect = []
    for f in range(2):
        o, R = np.array([0.02 * f, 0.09, 0]), np.eye(3)
        for k in range(3):
            if k > 0:
                o = o + R @ [0, seg[k - 1], 0]
            R = R @ rot((1, 0, 0), angles[3 * f + k])     # about its own x axis
            expect.append(o + R @ [0, 0.01, 0.004])
    assert np.allclose(pos, expect, atol=1e-12)
    # Row-major element names, in declaration order.
    assert [m.nodes[i].name for i in m.outputs] == [f"tip[{f}][{k}]" for f in range(2)
                                                    for k in range(3)]
    assert "joint[1][2].z" in {n.name for n in m.nodes}
    check_fd(m, q)


def test_rotating_a_frame_about_its_own_axis_moves_two_of_its_points(tmp_path):
    # The origin and the point on the axis stay where they are, so a joint costs two
    # rotations, the same with rotate_x and with rotate(f, axis: f.axis_x, center: f.o).
    for call in ("base.rotate_x(a)", "rotate(base, axis: base.axis_x, angle: a, center: base.o)"):
        m = model_from(tmp_path, f"""
            model j;
            param a : global = 0.7;
            frame base = frame(origin: (1, 2, 3), x: (1, 2, 4), y: (0, 2, 3), z: (1, 3, 3));
            frame j = {call};
            node p = j.at(0.1, 0.2, 0.3);
            """)
        assert kinds(m)["rotate"] == 2
        pos, q = evaluate(m, [0.7])[0], [0.7]
        o = np.array([1, 2, 3.0])
        axes = np.array([[0, 0, 1], [-1, 0, 0], [0, 1, 0.0]]).T      # columns x, y, z
        R = rot(axes[:, 0], 0.7) @ axes
        assert np.allclose(pos[0], o + R @ [0.1, 0.2, 0.3])
        check_fd(m, q)
    for axis, expect in (("y", (0, 1, 0)), ("z", (0, 0, 1))):
        m = model_from(tmp_path, f"""
            model j;
            param a : global = 0.4;
            frame f = frame(origin: (0, 0, 1)).rotate_{axis}(a);
            node p = f.at(1, 0, 0) - (0, 0, 1);
            """)
        pos = evaluate(m, [0.4])[0][0]
        assert np.allclose(pos, rot(expect, 0.4) @ [1, 0, 0])


def test_a_let_of_a_rotated_frame_is_computed_once_per_evaluation(tmp_path):
    # Sixteen nodes read four lets of rotated frames. Each let costs its rotated points
    # once (the child's points it turns, and their rotations), however often it is used.
    m = model_from(tmp_path, """
        model lets;
        param a[4] : global = 0.3;
        frame palm = frame(origin: (0, 0, 0));
        node n[16];
        for k in 0..4 {
          let j = rotate(palm.child(0.1 * k, 0, 0), axis: (0, 0, 1), angle: a[k]);
          for i in 0..4 {
            n[4 * k + i] = j.at(0.01 * i, 0.02, 0.003 * i);
          }
        }
        """)
    # Every k: four rotations. k = 0: of palm's own four nodes (the child at (0, 0, 0) is
    # palm's points); k = 1..3: of four invented ghosts for the child's points. Plus the
    # four nodes of palm. (Before lets were shared: four rotations per use, 64.)
    assert kinds(m)["rotate"] == 4 * 4
    assert sum(not n.normal for n in m.nodes) == 4 + 4 + 3 * 8
    q = [0.3, -0.2, 0.5, 1.1]
    pos, _ = evaluate(m, q)
    for k in range(4):
        for i in range(4):
            local = np.array([0.1 * k + 0.01 * i, 0.02, 0.003 * i])
            assert np.allclose(pos[4 * k + i], rot((0, 0, 1), q[k]) @ local)
    check_fd(m, q)


def test_a_let_of_a_rotated_point_is_one_node(tmp_path):
    m = model_from(tmp_path, """
        model lp;
        param a : global = 0.3;
        ghost p = fixed(1, 0, 0);
        let r = rotate(p, axis: (0, 0, 1), angle: a);
        node u = r + (0, 0, 1);
        node v = r * 2;
        node w = r;
        """)
    assert kinds(m)["rotate"] == 1
    pos, _ = evaluate(m, [0.3])
    r = rot((0, 0, 1), 0.3) @ [1, 0, 0]
    assert np.allclose(pos, [r + [0, 0, 1], 2 * r, r])


def test_multi_dimensional_node_arrays(tmp_path):
    m = model_from(tmp_path, """
        model grid;
        param s : local = 2;
        ghost o = fixed(0, 0, 0);
        node skin[2][3][4];
        for i in skin {
          for j in skin[i] {
            for k in skin[i][j] {
              skin[i][j][k] = o + (i, j, k) + s * (0, 0, 0.5);
            }
          }
        }
        lod row = [skin[1][2][k] for k in 0..4];
        ghost g[2][2];
        for i in 0..2 { for j in 0..2 { g[i][j] = skin[i][j][0] * 2; } }
        node last = g[1][1];
        """)
    names = [m.nodes[i].name for i in m.outputs]
    assert names[:3] == ["skin[0][0][0]", "skin[0][0][1]", "skin[0][0][2]"]
    assert names[23] == "skin[1][2][3]" and names[24] == "last"
    pos, _ = evaluate(m, [3.0])
    assert np.allclose(pos[4 * 3 * 1 + 4 * 2 + 3], [1, 2, 4.5])
    assert np.allclose(pos[24], [2, 2, 3])
    assert m.lods[0].nodes == [20, 21, 22, 23]


def test_frame_arrays_in_layers(tmp_path):
    m = model_from(tmp_path, """
        model lay;
        param a : global = 0.5;
        frame f[2];
        for i in 0..2 { f[i] = frame(origin: (i, 0, 0)); }
        layer bend {
          f[1] = f[1].rotate_z(a);
        }
        node p = f[1].at(0, 1, 0);
        node q = f[0].at(0, 1, 0);
        """)
    pos, _ = evaluate(m, [0.5])
    assert np.allclose(pos[0], np.array([1, 0, 0]) + rot((0, 0, 1), 0.5) @ [0, 1, 0])
    assert np.allclose(pos[1], [0, 1, 0])
    assert "f[1].y@base" in {n.name for n in m.nodes}


def test_functions_over_scalars_vectors_and_frames(tmp_path):
    m = model_from(tmp_path, """
        model fns;
        param raw[3]  : global = (50, 60, 70);
        param gain[3] : static = 0.02;
        fn angle(k) = gain[k] * (raw[k] - 40);
        fn mid(a, b) = (a + b) / 2;
        fn tip(f, length) = f.at(0, length, 0);
        fn twice(x) = mid(x, x) * 2;                       // a function may call another
        frame base = frame(origin: (0, 0, 0));
        ghost a = fixed(1, 2, 3);
        node n1 = mid(a, fixed(3, 2, 1));
        node n2 = tip(base.rotate_x(angle(1)), length: 0.5);
        node n3 = (angle(0), twice(angle(2)), 0);
        node m1[2];
        for i in 0..2 {
          fn shifted(p) = p + (i, 0, 0);                   // a function sees its block
          m1[i] = shifted(a);
        }
        """)
    q = defaults(m)
    pos, _ = evaluate(m, q)
    assert np.allclose(pos[0], [2, 2, 2])
    assert np.allclose(pos[1], rot((1, 0, 0), 0.02 * 20) @ [0, 0.5, 0])
    assert np.allclose(pos[2], [0.2, 1.2, 0])
    assert np.allclose(pos[3:5], [[1, 2, 3], [2, 2, 3]])
    check_fd(m, q)


def test_functions_defined_in_a_loop_see_each_iteration(tmp_path):
    m = model_from(tmp_path, """
        model loopfn;
        ghost a = fixed(0, 0, 0);
        node n[3];
        for i in 0..3 {
          fn shifted(p) = p + (i, 2 * i, 0);
          n[i] = shifted(a);
        }
        """)
    assert np.allclose(evaluate(m, [])[0], [[0, 0, 0], [1, 2, 0], [2, 4, 0]])


def test_constants_units_and_conditional_expressions(tmp_path):
    m = model_from(tmp_path, """
        model consts;
        param deg : global = 30;
        let sizes = [1, 2, 3];
        node a = fixed(pi, radians(180), degrees(pi / 2));
        node b = fixed(0, 0, 0) + (sin(radians(deg)), 0, 0);
        node c[4];
        for i in 0..4 {
          // the branch not taken is not evaluated: sizes[i] would be out of range for i = 3
          let w = if i < 3 { sizes[i] } else if i == 3 { 10 } else { sizes[99] };
          c[i] = fixed(w, 0, 0);
        }
        """)
    pos, _ = evaluate(m, [30.0])
    assert np.allclose(pos[0], [math.pi, math.pi, 90])
    assert np.allclose(pos[1], [0.5, 0, 0])
    assert np.allclose(pos[2:], [[1, 0, 0], [2, 0, 0], [3, 0, 0], [10, 0, 0]])
    check_fd(m, [30.0])


ERRORS = [
    # (source, line, col, words)
    ("model m;\nfn f(x) = f(x);\nnode n = fixed(f(1), 0, 0);\n", 2, 11,
     ["calls itself", "f -> f", "recursive"]),
    ("model m;\nfn f(x) = g(x);\nfn g(x) = f(x);\nnode n = fixed(f(1), 0, 0);\n", None, None,
     ["calls itself", "f -> g -> f"]),
    ("model m;\nfn f(x, y) = x + y;\nnode n = fixed(f(1), 0, 0);\n", 3, 16,
     ["missing the argument 'y'"]),
    ("model m;\nfn f(x) = x;\nnode n = fixed(f(1, 2), 0, 0);\n", 3, 21,
     ["takes 1 argument (x), but 2 were given"]),
    ("model m;\nfn f(size) = size;\nnode n = fixed(f(sise: 1), 0, 0);\n", 3, 18,
     ["no argument 'sise'", "did you mean 'size'"]),
    ("model m;\nfn f(x, x) = x;\n", 2, 9, ["two parameters named 'x'"]),
    ("model m;\nfn angle(k) = k;\nnode n = fixed(angle, 0, 0);\n", 3, 16,
     ["'angle' is a function", "angle(k)"]),
    ("model m;\nfn angle(k) = k;\nnode n = fixed(angel(1), 0, 0);\n", 3, 16,
     ["unknown function 'angel'", "did you mean 'angle'"]),
    ("model m;\nparam s : global = 0;\nlet a = if s > 0 { 1 } else { 2 };\n"
     "node n = fixed(a, 0, 0);\n", 3, 12, ["compile time", "parameter 's'"]),
    ("model m;\nframe f[2][3];\nf[0] = frame(origin: (0, 0, 0));\n", 3, 1,
     ["'f[0]' is an array of 3 frames", "f[0][i]"]),
    ("model m;\nnode c[2][3];\nc[1][3] = fixed(0, 0, 0);\n", 3, 6,
     ["index 3 is out of range for 'c[1]'", "3 nodes"]),
    ("model m;\nnode c[2][3];\nc[2][0] = fixed(0, 0, 0);\n", 3, 3,
     ["index 2 is out of range for 'c'", "2 x 3 nodes", "0..1"]),
    ("model m;\nnode c[2];\nc[0][1] = fixed(0, 0, 0);\nc[1] = fixed(0, 0, 0);\n", 3, 6,
     ["'c' has 1 dimension", "1 index"]),
    ("model m;\nframe f[2];\nfor i in 0..2 { f[i] = frame(origin: (i, 0, 0)); }\n"
     "f[1] = frame(origin: (0, 0, 0));\n", 4, 1, ["'f[1]' is already defined", "frame"]),
    ("model m;\nframe f[2];\nf[0] = frame(origin: (0, 0, 0));\n", 2, 7,
     ["'f[1]' is declared but never defined"]),
    ("model m;\nframe f;\n", 2, 1, ["frame f[N]"]),
    ("model m;\nparam p[2][2] : global = 0;\n", 2, 12, ["one dimension"]),
    ("model m;\nframe f = frame(origin: (0, 0, 0));\nframe g = f.rotate_q(1);\n", 3, 11,
     ["no method 'rotate_q'", "did you mean 'rotate_"]),
]


@pytest.mark.parametrize("src,line,col,name,what,x", [
    ("model m;\nfn norm(v) = v.x;\nnode n = fixed(norm((3, 4, 0)), 0, 0);\n", 2, 4, "norm",
     "function", [3.0]),
    ("model m;\nlet pi = 3;\nnode n = fixed(pi, 0, 0);\n", 2, 5, "pi", "constant", [3.0]),
    ("model m;\nnode n[2];\nfor pi in 0..2 { n[pi] = fixed(pi, 0, 0); }\n", 3, 11, "pi",
     "constant", [0.0, 1.0]),
])
def test_a_name_hides_a_built_in_with_a_warning(tmp_path, src, line, col, name, what, x):
    """Issue 24: models written before a built-in existed keep compiling; the user's
    definition is the one used."""
    path = write(tmp_path, src)
    r = run_dagc("eval", path)
    assert r.returncode == 0, r.stderr
    assert f":{line}:{col}: warning: '{name}' hides the built-in {what} '{name}'" in r.stderr
    assert [p[0] for p in json.loads(r.stdout)["positions"]] == x


@pytest.mark.parametrize("src,line,col,words", ERRORS)
def test_errors(tmp_path, src, line, col, words):
    path = write(tmp_path, src)
    r = run_dagc("check", path)
    assert r.returncode == 1, r.stdout
    check_diagnostic(r.stderr, path, line, col, words)


def test_an_error_in_a_function_body_notes_the_call(tmp_path):
    path = write(tmp_path, "model m;\nfn f(x) = x + (1, 0);\nnode n = fixed(0, 0, 0) + f(1);\n")
    r = run_dagc("check", path)
    assert r.returncode == 1
    assert "m.dag:2:15: error: a tuple of 2 values is not a vec3" in r.stderr
    assert "m.dag:3:27: note: in this call of 'f'" in r.stderr


def test_documented_values_arrays_of_tuples_scalars_frames_and_conditions(tmp_path):
    m = model_from(tmp_path, """
        model docs;
        param raw[2] : global = (10, 20);
        let bases = [(0.02, 0.09, 0), (0, 0.095, 0)];        // tuples of three: vectors
        let seg = [[0.045, 0.028], [0.05, 0.03]];            // nested arrays
        let ang = [0.01 * raw[0], 0.02 * raw[1]];            // parameter-dependent scalars
        let mixed = [1, (1, 2, 3), raw[0]];                  // of different types
        frame palm = frame(origin: (0, 0, 0));
        let fs = [palm.child(bases[i].x, bases[i].y, 0) for i in 0..2];   // frames
        fn pick(flag, a, b) = if flag { a } else { b };     // a condition as an argument
        node n[2];
        for i in 0..2 {
          let last = i == 1;                                 // a boolean let
          n[i] = pick(last, fs[i].rotate_z(ang[i]), fs[i]).at(seg[i][1], 0, 0)
                 + (mixed[2] - raw[0] + mixed[0] - 1) * mixed[1];
        }
        node k = pick(flag: not true, a: palm.o, b: palm.x);
        """)
    q = [10.0, 20.0]
    pos, _ = evaluate(m, q)
    assert np.allclose(pos[0], [0.02 + 0.028, 0.09, 0])
    assert np.allclose(pos[1], np.array([0, 0.095, 0]) + rot((0, 0, 1), 0.4) @ [0.03, 0, 0])
    assert np.allclose(pos[2], [1, 0, 0])
    check_fd(m, q)
