"""Each construct of the language, evaluated: positions against numbers worked out here,
Jacobians against central finite differences of the evaluator's own positions."""
import math

import numpy as np
import pytest

from dagc.evaluate import evaluate

from helpers import check_fd, defaults, model_from


def positions(m, **values):
    q = defaults(m)
    for k, v in values.items():
        name = k.replace("__", "[") + "]" if "__" in k else k
        q[m.param_index(name)] = v
    return evaluate(m, q)[0], q


def rodrigues(p, axis, angle, c=(0, 0, 0)):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    v = np.asarray(p, float) - c
    return c + v * math.cos(angle) + np.cross(k, v) * math.sin(angle) + k * k.dot(v) * (1 - math.cos(angle))


def test_paper_dependencies_and_kinds(tmp_path):
    m = model_from(tmp_path, """
        model deps;
        param s : local = 0.5;
        ghost o = fixed(1, 2, 3);
        ghost a = fixed(0, 1, 0);
        node lin = 0.2 * o + 0.8 * a;
        node add = o + s * (1, 0, 2);
        node l2 = lerp(o, a, 0.25);
        node mn = mean(o, a, lin);
        """)
    kinds = {n.name: n.dep.kind for n in m.nodes}
    assert kinds == {"o": "fixed", "a": "fixed", "lin": "linear", "add": "add_vector",
                     "l2": "linear", "mn": "linear"}
    p, q = positions(m, s=2.0)
    o, a = np.array([1, 2, 3.0]), np.array([0, 1, 0.0])
    lin = 0.2 * o + 0.8 * a
    assert np.allclose(p, [lin, o + 2 * np.array([1, 0, 2]), 0.75 * o + 0.25 * a,
                           (o + a + lin) / 3])
    _, jac = evaluate(m, q)
    assert np.allclose(jac[3:6, 0], [1, 0, 2]) and np.all(jac[[0, 1, 2, 6, 7, 8], 0] == 0)


def test_rotate_transform_affine_scale(tmp_path):
    m = model_from(tmp_path, """
        model maps;
        param ang : global = 0.3;
        param k[3] : global = (0.2, 1, 0.1);
        param q[4] : global = (0.9, 0.1, -0.2, 0.3);
        param t[3] : global = (1, 2, 3);
        param sc : local = 1.5;
        ghost p = fixed(0.5, -0.2, 0.7);
        ghost c = fixed(0.1, 0.1, 0.1);
        node r = rotate(p, axis: (k[0], k[1], k[2]), angle: ang, center: c);
        node tr = transform(p, rotation: rotation(quat(q[0], q[1], q[2], q[3])), translation: (t[0], t[1], t[2]));
        node af = affine(p, mat3((sc, 0, 0), (0, 1, ang), (0, 0, 1)), (0, 0, sc));
        node sl = scale(p, sc, center: c);
        node mv = rotation(axis: (0, 0, 1), angle: ang) * p;
        node tp = transpose(mat3((1, 2, 3), (4, 5, 6), (7, 8, 9))) * p;
        """)
    kinds = [m.nodes[i].dep.kind for i in m.outputs]
    assert kinds == ["rotate", "transform", "affine", "scale", "affine", "affine"]
    pos, q = positions(m)
    p, c = np.array([0.5, -0.2, 0.7]), np.array([0.1, 0.1, 0.1])
    assert np.allclose(pos[0], rodrigues(p, (0.2, 1, 0.1), 0.3, c))
    w, x, y, z = np.array([0.9, 0.1, -0.2, 0.3]) / np.linalg.norm([0.9, 0.1, -0.2, 0.3])
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    assert np.allclose(pos[1], R @ p + [1, 2, 3])
    assert np.allclose(pos[2], np.array([[1.5, 0, 0], [0, 1, 0.3], [0, 0, 1]]) @ p + [0, 0, 1.5])
    assert np.allclose(pos[3], c + 1.5 * (p - c))
    assert np.allclose(pos[4], rodrigues(p, (0, 0, 1), 0.3))
    assert np.allclose(pos[5], np.array([[1, 4, 7], [2, 5, 8], [3, 6, 9]]) @ p)
    check_fd(m, q)


def test_vector_algebra(tmp_path):
    m = model_from(tmp_path, """
        model algebra;
        param s : local = 0.7;
        ghost a = fixed(1, 2, 3);
        ghost b = fixed(-1, 0.5, 2) + s * (0, 1, 0);
        node cr = a + cross(a, b);
        node nz = normalize(b) * 2;
        node dn = fixed(0, 0, 0) + (dot(a, b), norm(b), b.y) ;
        node sv = s * (a - b) / 2;
        node neg = -b;
        node fs = (sin(s), cos(s) ^ 2, atan2(s, 2) + min(s, 0.5) + max(s, 0.1) + clamp(s, 0, 0.6));
        """)
    pos, q = positions(m, s=0.9)
    a = np.array([1, 2, 3.0])
    b = np.array([-1, 1.4, 2])
    assert np.allclose(pos[0], a + np.cross(a, b))
    assert np.allclose(pos[1], 2 * b / np.linalg.norm(b))
    assert np.allclose(pos[2], [a.dot(b), np.linalg.norm(b), 1.4])
    assert np.allclose(pos[3], 0.9 * (a - b) / 2)
    assert np.allclose(pos[4], -b)
    assert np.allclose(pos[5], [math.sin(0.9), math.cos(0.9) ** 2,
                                math.atan2(0.9, 2) + 0.5 + 0.9 + 0.6])
    check_fd(m, [0.45])


def test_frames_child_at_translate(tmp_path):
    m = model_from(tmp_path, """
        model hand;
        param a : global = 0.4;
        param d[3] : global = 0;
        frame palm = frame(origin: (0, 0, 0));
        frame base = palm.child(0.02, 0.09, 0);
        frame j = rotate(base, axis: base.axis_x, angle: a, center: base.o);
        frame moved = translate(j, (d[0], d[1], d[2]));
        node tip = j.at(0, 0.03, 0.005);
        node tip2 = moved.at(0, 0.03, 0.005);
        node o = j.o;
        """)
    pos, q = positions(m, a=0.5, d__0=0.1)
    assert np.allclose(pos[2], [0.02, 0.09, 0])
    expect = np.array([0.02, 0.09, 0]) + rodrigues((0, 0.03, 0.005), (1, 0, 0), 0.5)
    assert np.allclose(pos[0], expect)
    assert np.allclose(pos[1], expect + [0.1, 0, 0])
    ghosts = [n.name for n in m.nodes if not n.normal]
    assert {"palm.o", "palm.x", "base.o", "j.z", "moved.y"} <= set(ghosts)
    check_fd(m, q)


def test_declarative_order_and_final_versions(tmp_path):
    m = model_from(tmp_path, """
        model order;
        node b = a + (0, 1, 0);          // a is defined below, and moved by a layer
        node a = fixed(1, 0, 0);
        param s : local = 0;
        layer push {
          a = a + s * (1, 0, 0);
        }
        """)
    pos, _ = positions(m, s=2.0)
    assert np.allclose(pos, [[3, 1, 0], [3, 0, 0]])
    assert [m.nodes[i].name for i in m.outputs] == ["b", "a"]
    names = {n.name: n.normal for n in m.nodes}
    assert names == {"a@base": False, "a": True, "b": True}


def test_layer_assigns_are_once_per_layer_even_inside_a_loop(tmp_path):
    from dagc.diagnostics import DagError
    with pytest.raises(DagError) as e:
        model_from(tmp_path, """
            model layers;
            param s : local = 0;
            node c = fixed(0, 0, 0);
            layer one {
              c = c + s * (0, 1, 0);
              c = c + s * (0, 1, 0);
            }
            """)
    assert "more than once" in e.value.diagnostics[0].message


def test_layer_semantics_values(tmp_path):
    m = model_from(tmp_path, """
        model layers;
        param s : local = 0;
        param u : local = 0;
        node c[2];
        for i in 0..2 { c[i] = fixed(i, 0, 0); }
        layer one {
          c[0] = c[0] + s * (0, 1, 0);
          c[1] = c[0] + (1, 0, 0);
        }
        layer two {
          c[1] = c[1] + u * (0, 0, 1);
          c[0] = c[1] - (0, 0, 5);       // c[1] after layer one, before two
        }
        """)
    pos, q = positions(m, s=2.0, u=3.0)
    # layer one: c0 = (0,2,0); c1 = old c0 + (1,0,0) = (1,0,0)
    # layer two: c1 = (1,0,3); c0 = c1(after one) - (0,0,5) = (1,0,-5)
    assert np.allclose(pos, [[1, 0, -5], [1, 0, 3]])
    ghosts = sorted(n.name for n in m.nodes if not n.normal)
    assert ghosts == ["c[0]@base", "c[0]@one", "c[1]@base", "c[1]@one"]


def test_loops_ifs_lets_arrays_weights(tmp_path):
    (tmp_path / "w.csv").write_text("index,a,b\n0,0.5,\n1,,1\n2,0.25,0\n3,1,0\n")
    m = model_from(tmp_path, """
        model loops;
        weights wa = csv("w.csv", column: "a");
        let base = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0)];
        let k = 2 ^ 3 ^ 0.5 + -2 ^ 2;      // right associative; -(2^2)
        param s : local = 0;
        node n[4];
        for i, p in base {
          if i % 2 == 0 and not (i == 2) {
            n[i] = fixed(p.x, k, floor(7 / 2));
          } else if i == 2 or i > 100 {
            n[i] = fixed(p.x, round(2.5), ceil(0.1));
          } else {
            n[i] = fixed(p.x, -1, 0);
          }
        }
        layer w {
          for i, x in wa { n[i] = n[i] + (s * x) * (0, 0, 1); }
        }
        lod even = [n[i] for i in 0..4 if i % 2 == 0];
        lod firsts = [n[0], n[1]];
        landmark third = n[2];
        """)
    pos, q = positions(m, s=2.0)
    k = 2 ** (3 ** 0.5) - 4
    assert np.allclose(pos, [[0, k, 3 + 1.0], [1, -1, 0], [2, 3, 1 + 0.5], [3, -1, 2]])
    assert [(l.name, l.nodes) for l in m.lods] == [("even", [0, 2]), ("firsts", [0, 1])]
    assert [(l.name, l.node) for l in m.landmarks] == [("third", 2)]
    p_lod, j_lod = evaluate(m, q, "even")
    assert np.allclose(p_lod, pos[[0, 2]])


def test_mesh_polygons_fan_into_triangles_and_negative_indices(tmp_path):
    (tmp_path / "quad.obj").write_text(
        "# a quad and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\n"
        "f 1/1 2/1/1 3//1 4\nf -4 -3 -1\n")
    m = model_from(tmp_path, """
        model meshy;
        mesh face = obj("quad.obj");
        quad face[0], face[1], face[2], face[3];
        """)
    assert m.triangles == [(0, 1, 2), (0, 2, 3), (0, 1, 3), (0, 1, 2), (0, 2, 3)]
    assert [m.nodes[i].name for i in m.outputs] == ["face[0]", "face[1]", "face[2]", "face[3]"]


def test_landmarks_from_a_table(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "lm.csv").write_text("name,index\ntip,2\nbase,0\n")
    m = model_from(tmp_path, """
        model lm;
        mesh face = obj("tri.obj");
        landmarks face = csv("lm.csv");
        """)
    assert [(l.name, l.node) for l in m.landmarks] == [("tip", 2), ("base", 0)]
    (tmp_path / "lm.csv").write_text("name,index\ntip,7\n")
    from dagc.diagnostics import DagError
    with pytest.raises(DagError) as e:
        model_from(tmp_path, 'model lm;\nmesh face = obj("tri.obj");\nlandmarks face = csv("lm.csv");\n')
    d = e.value.diagnostics[0]
    assert d.loc.file.endswith("lm.csv") and d.loc.line == 2 and "out of range" in d.message


def test_imports_join_once_and_relative_paths(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "a.dag").write_text('import "b.dag";\nghost ga = gb + (1, 0, 0);\n')
    (tmp_path / "lib" / "b.dag").write_text('ghost gb = fixed(0, 0, 1);\n')
    m = model_from(tmp_path, """
        model imp;
        import "lib/a.dag";
        import "lib/b.dag";       // already imported: nothing happens
        node n = ga + gb;
        """)
    pos, _ = positions(m)
    assert np.allclose(pos, [[1, 0, 2]])
    assert sorted(p.rsplit("/", 1)[1] for p in m.inputs) == ["a.dag", "b.dag", "m.dag"]


def test_params_kinds_bounds_arrays(tmp_path):
    m = model_from(tmp_path, """
        model params;
        param width : static = 1.0 in [0.01, 10] "edge length along x, metres";
        param rot[4] : global = (1, 0, 0, 0) "pose quaternion w x y z";
        param t[3] : global = 0.5;
        param jaw : local;
        node n = fixed(0, 0, 0) + width * (1, 0, 0) + jaw * (0, 1, 0);
        """)
    assert [(p.name, p.kind, p.default) for p in m.params] == [
        ("width", "static", 1.0), ("rot[0]", "global", 1.0), ("rot[1]", "global", 0.0),
        ("rot[2]", "global", 0.0), ("rot[3]", "global", 0.0), ("t[0]", "global", 0.5),
        ("t[1]", "global", 0.5), ("t[2]", "global", 0.5), ("jaw", "local", 0.0)]
    assert (m.params[0].lo, m.params[0].hi) == (0.01, 10)
    assert m.params[0].description == "edge length along x, metres"


def test_numbers_and_ranges_lex_as_specified(tmp_path):
    m = model_from(tmp_path, """
        model nums;
        node n[3];
        for i in 0..3 { n[i] = fixed(.5 * i, 1e-3, 1.5e2); }   // 0..3 is 0, .., 3
        """)
    pos, _ = positions(m)
    assert np.allclose(pos, [[0, 1e-3, 150], [0.5, 1e-3, 150], [1, 1e-3, 150]])


def test_strict_grammar_has_no_conflicts():
    from dagc.parser import make_parser
    make_parser(strict=True)     # raises on any LALR conflict or terminal collision


def test_spec_quotes_the_grammar_whole():
    import os
    from helpers import ROOT
    spec = open(os.path.join(ROOT, "spec", "grammar.md")).read()
    grammar = open(os.path.join(ROOT, "dagc", "grammar.lark")).read()
    assert "```lark\n" + grammar + "```" in spec
