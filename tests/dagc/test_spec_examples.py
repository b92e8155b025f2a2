"""The examples of spec/language.md, run as they stand there. Each test takes a code block
of the spec by its first line, completes a fragment with the declarations it assumes
(written here, before or after the block), and checks what it computes against numbers
worked out here with numpy. An example edited in the spec is tested as edited; one that
no longer runs, or computes something else, fails here; a new block fails
test_every_example_is_tested until a test takes it."""
import math
import os
import re

import numpy as np
import pytest

from dagc.evaluate import evaluate

from helpers import ROOT, check_fd, defaults, kinds, model_from, rot

SPEC = os.path.join(ROOT, "spec", "language.md")


def spec_blocks():
    """The code blocks of the spec (fenced with ``` at the start of a line)."""
    text = open(SPEC, encoding="utf-8").read()
    return [m.group(1) for m in re.finditer(r"^```\n(.*?)^```$", text, re.M | re.S)]


def block(first_line):
    """The one block of the spec whose first line starts with `first_line`."""
    found = [b for b in spec_blocks() if b.startswith(first_line)]
    assert len(found) == 1, f"{len(found)} blocks of spec/language.md start with {first_line!r}"
    return found[0]


# The first lines of the blocks the tests below take, in the spec's order.
EXAMPLES = [
    "model cube;",
    "param width  : static",
    "param a[4]",
    "ghost origin = fixed(0, 0, 0);",
    "frame palm = frame(origin: (0, 0, 0));",
    "frame joint[5][4];",
    "fn angle(k)",
    "let seg = [0.045, 0.028, 0.02];",
    "param raw[2] : global = (10, 20);",
    'mesh face = obj("face_mask.obj");',
    "layer brow_raise {",
    "triangle a, b, c;",
    "landmark nose_tip = face[412];",
    'import "parts/frames.dag";',
]


def example(first_line):
    assert first_line in EXAMPLES
    return block(first_line)


def run(tmp_path, text, before="", after="", name="example"):
    return model_from(tmp_path, f"model {name};\n{before}\n{text}\n{after}\n")


def at(m, values=None):
    """Positions by node name, at the defaults changed by `values` (name -> value)."""
    q = defaults(m)
    for k, v in (values or {}).items():
        q[m.param_index(k)] = v
    pos, _ = evaluate(m, q)
    return {m.nodes[i].name: pos[k] for k, i in enumerate(m.outputs)}, q


X, Y, Z = np.eye(3)


def test_a_file(tmp_path):
    text = example("model cube;")
    m = model_from(tmp_path, text)
    pos, q = at(m, {"width": 2.0})
    for i in range(8):
        expect = [2 * (i % 2) - 1, 2 * ((i // 2) % 2) - 1, 2 * (i // 4) - 1]
        assert np.allclose(pos[f"c[{i}]"], expect)
    assert m.triangles == [(0, 1, 3), (0, 3, 2)]
    check_fd(m, q)


def test_parameters(tmp_path):
    m = run(tmp_path, example("param width  : static"), after="""
        node n = fixed(0, 0, 0) + width * (1, 0, 0) + jaw * (0, 1, 0) + t[2] * (0, 0, 1);
        """)
    assert [(p.name, p.kind, p.default) for p in m.params] == [
        ("width", "static", 1.0), ("rot[0]", "global", 1.0), ("rot[1]", "global", 0.0),
        ("rot[2]", "global", 0.0), ("rot[3]", "global", 0.0), ("t[0]", "global", 0.0),
        ("t[1]", "global", 0.0), ("t[2]", "global", 0.0), ("jaw", "local", 0.0)]
    assert [(p.lo, p.hi) for p in (m.params[0], m.params[-1], m.params[1])] == [
        (0.01, 10), (0, 1), (None, None)]
    assert m.params[0].description == "edge length along x, metres"
    pos, _ = at(m, {"width": 3, "jaw": 0.5, "t[2]": -1})
    assert np.allclose(pos["n"], [3, 0.5, -1])


def test_what_a_let_of_a_frame_costs(tmp_path):
    m = run(tmp_path, example("param a[4]"))
    # Two rotations per let (k = 0..3) and two for the frame f.
    assert kinds(m)["rotate"] == 2 * 4 + 2
    ghosts = [n.name for n in m.nodes if not n.normal]
    # palm's four points; per let with k >= 1 two operand ghosts and two rotations, for
    # k = 0 (the child is palm) the two rotations; f's named points.
    assert len(ghosts) == 4 + 3 * 4 + 2 + 6
    names = {n.name: n.dep.kind for n in m.nodes}
    assert {k: names[k] for k in ("f.x~1", "f.x", "f.y~1", "f.y", "f.o", "f.z")} == {
        "f.x~1": "linear", "f.x": "rotate", "f.y~1": "linear", "f.y": "rotate",
        "f.o": "linear", "f.z": "linear"}
    q = [0.3, -0.2, 0.5, 1.1]
    pos, _ = at(m, {f"a[{k}]": q[k] for k in range(4)})
    for k in range(4):
        for i in range(4):
            o = np.array([0.1 * k, 0, 0])
            local = np.array([0.01 * i, 0.02, 0.003 * i])
            # The child's axis points are o + (1, 0, 0) etc.; turning them (not the
            # origin) about z through the world origin: the frame is turned about the
            # world's z axis and its own origin stays.
            assert np.allclose(pos[f"n[{4 * k + i}]"], o + rot(Z, q[k]) @ local)
    check_fd(m, q)


def test_a_function_is_inlined_at_each_call_and_a_let_computed_once(tmp_path):
    # The spec's advice after the example above: bind a function's frame with a let.
    m = run(tmp_path, """
        param a : global = 0.3;
        frame palm = frame(origin: (0, 0, 0));
        fn bend(f, x) = f.rotate_x(x);
        node p = bend(palm, a).at(0, 1, 0);
        node q = bend(palm, a).at(0, 0, 1);
        """)
    assert kinds(m)["rotate"] == 2 * 2
    m = run(tmp_path, """
        param a : global = 0.3;
        frame palm = frame(origin: (0, 0, 0));
        fn bend(f, x) = f.rotate_x(x);
        let b = bend(palm, a);
        node p = b.at(0, 1, 0);
        node q = b.at(0, 0, 1);
        """)
    assert kinds(m)["rotate"] == 2
    pos, _ = at(m, {"a": 0.3})
    assert np.allclose([pos["p"], pos["q"]], [rot(X, 0.3) @ Y, rot(X, 0.3) @ Z])


def test_nodes(tmp_path):
    m = run(tmp_path, example("ghost origin = fixed(0, 0, 0);"),
            before="param width : static = 1;")
    pos, q = at(m, {"width": 2.5})
    assert list(pos) == ["tip", "c[0]", "c[1]"]
    assert np.allclose([pos["tip"], pos["c[0]"], pos["c[1]"]],
                       [[2.5, 0, 0], [0, 0, -1], [2.5, 0, 1]])
    assert [n.name for n in m.nodes if not n.normal] == ["origin"]


HAND_PARAMS = """
    param raw[20]    : global = 100 in [0, 255];
    param gain[20]   : static = 0.01;
    param offset[20] : static = 40;
    """


def test_frames(tmp_path):
    m = run(tmp_path, example("frame palm = frame(origin: (0, 0, 0));"), before=HAND_PARAMS)
    pos, q = at(m, {"raw[4]": 170, "gain[4]": 0.02})
    angle = 0.02 * (170 - 40)
    base_o = np.array([0.02, 0.09, 0])
    assert np.allclose(pos["k"], base_o + rot(X, angle) @ [0, 0.03, 0.005])
    check_fd(m, q)


def test_frame_arrays(tmp_path):
    knuckle = [[0.02 * f - 0.04, 0.09 - 0.005 * f] for f in range(5)]
    seg = [[0.045, 0.028, 0.02], [0.05, 0.03, 0.022], [0.048, 0.029, 0.021],
           [0.044, 0.027, 0.019], [0.035, 0.022, 0.018]]
    before = HAND_PARAMS + f"""
        fn angle(k) = gain[k] * (raw[k] - offset[k]);
        frame palm = frame(origin: (0, 0, 0));
        let knuckle = {knuckle};
        let seg = {seg};
        """
    after = """
        node tip[5][4];
        for f in 0..5 { for k in 0..4 { tip[f][k] = joint[f][k].at(0.001, 0.01, 0.002); } }
        """
    m = run(tmp_path, example("frame joint[5][4];"), before=before, after=after)
    raw = np.linspace(20, 230, 20)
    pos, q = at(m, {f"raw[{i}]": raw[i] for i in range(20)})
    for f in range(5):
        o, R = np.array([knuckle[f][0], knuckle[f][1], 0]), np.eye(3)
        for k in range(4):
            if k > 0:
                o = o + R @ [0, seg[f][k - 1], 0]
            R = R @ rot(X, 0.01 * (raw[4 * f + k] - 40))      # about its own x axis
            assert np.allclose(pos[f"tip[{f}][{k}]"], o + R @ [0.001, 0.01, 0.002])
    assert "joint[1][2].o" in {n.name for n in m.nodes}
    check_fd(m, q)


def test_functions(tmp_path):
    before = HAND_PARAMS + """
        frame palm = frame(origin: (0, 0, 0));
        frame joint[2][3];
        for f in 0..2 { for k in 0..3 { joint[f][k] = palm.child(f, k, 0.5); } }
        """
    m = run(tmp_path, example("fn angle(k)"), before=before, after="node jy = j.y;")
    pos, q = at(m, {"raw[3]": 90})
    # knuckle(joint[1][2], 0.004, -0.002) = joint[1][2].at(0.004, 0, -0.002)
    assert np.allclose(pos["k"], [1 + 0.004, 2, 0.5 - 0.002])
    # bend(palm, angle(3)): palm turned about its x axis by 0.01 * 50, then its child at
    # (0, 0.03, 0); j.y is that frame's y axis point.
    R = rot(X, 0.5)
    assert np.allclose(pos["jy"], R @ [0, 0.03, 0] + R @ Y)
    check_fd(m, q)


def test_compile_time(tmp_path):
    m = run(tmp_path, example("let seg = [0.045, 0.028, 0.02];"))
    pos, _ = at(m)
    expect = {0: (0, 0.5, 0), 1: (1, 0.3, 0), 2: (2, 0.3, 0.028), 3: (3, 0.2, 0),
              4: (4, 0.2, 0.028), 5: (5, 0.2, 0), 6: (6, 0.2, 0.028), 7: (7, 0, 0.2)}
    for i, p in expect.items():
        assert np.allclose(pos[f"c[{i}]"], p), i
    assert [(l.name, l.nodes) for l in m.lods] == [("even", [0, 2, 4, 6])]


def test_arrays_of_every_kind_of_value(tmp_path):
    m = run(tmp_path, example("param raw[2] : global = (10, 20);"))
    pos, q = at(m, {"raw[1]": 30})
    assert np.allclose(pos["tip[0]"], [0.02 + 0.045 + 0.028, 0.09, 0])
    assert np.allclose(pos["tip[1]"],
                       np.array([0, 0.095, 0]) + rot(Z, 0.02 * 30) @ [0.05 + 0.03, 0, 0])
    check_fd(m, q)


def write_data(tmp_path, vertices=4):
    lines = [f"v {i} {i % 2} 0" for i in range(vertices)]
    lines += [f"f {i + 1} {i + 2} {i + 3}" for i in range(0, vertices - 2, 2)]
    (tmp_path / "face_mask.obj").write_text("\n".join(lines) + "\n")
    (tmp_path / "face_regions.csv").write_text("index,brow,jaw\n1,0.5,\n3,1,0.2\n")
    (tmp_path / "face_landmarks.csv").write_text("name,index\nbrow_tip,3\nstart,0\n")


def test_meshes_data_files_and_layers(tmp_path):
    write_data(tmp_path)
    m = run(tmp_path, example('mesh face = obj("face_mask.obj");'))
    pos, _ = at(m)
    assert np.allclose([pos[f"face[{i}]"] for i in range(4)],
                       [[0, 0, 0], [1, 1, 0], [2, 0, 0], [3, 1, 0]])
    assert m.triangles == [(0, 1, 2)]
    assert [(l.name, l.node) for l in m.landmarks] == [("brow_tip", 3), ("start", 0)]
    m = run(tmp_path, example('mesh face = obj("face_mask.obj");'),
            after='param brow : local = 0 in [-1, 1];\n' + example("layer brow_raise {"))
    pos, q = at(m, {"brow": 1})
    assert np.allclose([pos[f"face[{i}]"] for i in range(4)],
                       [[0, 0, 0], [1, 1 + 0.5 * 0.012, 0], [2, 0, 0], [3, 1 + 0.012, 0]])
    assert sorted(n.name for n in m.nodes if not n.normal) == ["face[1]@base",
                                                               "face[3]@base"]
    check_fd(m, q)


def test_topology(tmp_path):
    before = "".join(f"node {n} = fixed({i}, {i % 2}, 0);\n" for i, n in enumerate("abcd"))
    m = run(tmp_path, example("triangle a, b, c;"), before=before)
    assert m.triangles == [(0, 1, 2), (0, 1, 2), (0, 2, 3)]


def test_landmarks_and_lods(tmp_path):
    write_data(tmp_path, vertices=1101)
    m = run(tmp_path, example("landmark nose_tip = face[412];"),
            before='mesh face = obj("face_mask.obj");')
    assert [(l.name, l.node) for l in m.landmarks] == [("nose_tip", 412)]
    assert [(l.name, l.nodes) for l in m.lods] == [("coarse", list(range(0, 1101, 4)))]


def test_imports(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "frames.dag").write_text(
        "frame palm = frame(origin: (0, 0, 1));\n")
    m = run(tmp_path, example('import "parts/frames.dag";'), after="node n = palm.y;")
    pos, _ = at(m)
    assert np.allclose(pos["n"], [0, 1, 1])


def test_every_example_is_tested():
    firsts = [b.splitlines()[0] for b in spec_blocks()]
    taken = [[f for f in firsts if f.startswith(e)] for e in EXAMPLES]
    assert all(len(t) == 1 for t in taken), list(zip(EXAMPLES, taken))
    untested = [f for f in firsts if not any(f.startswith(e) for e in EXAMPLES)]
    assert not untested, f"examples of spec/language.md that no test runs: {untested}"
