"""The back end on frame chains (frames.py, and the seeds and frames of lower.py): the
analysis finds the frames of articulated models, proves only rotations orthonormal, and
the generated code of frame chains equals the reference evaluator with and without it."""

from __future__ import annotations

import os
import random
import shutil
import sys

import numpy as np
import pytest

import harness
from dagc.backend import Options
from dagc.backend.emit import generate
from dagc.backend.frames import _Rotations, analyse
from dagc.backend.program import LoopUnit, build_program
from dagc.frontend import load_model
from test_properties import check_against_reference

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
needs_cxx = pytest.mark.skipif(shutil.which(harness.CXX) is None, reason="no C++ compiler")

# Two fingers of three joints on a posed palm, in the language of articulated models:
# frame arrays, rotate_x/z, functions, a pose from a quaternion, nodes on every segment,
# skin over each joint that is the mean of two segments' points, a thumb whose frame has
# axes of its own at rest (so its joints turn about an axis that is no coordinate axis of
# the palm), and one node that is no frame's (a midpoint of two fingertips, scaled).
HAND = """
model two_fingers;
param raw[6]    : global = 100 in [1, 254];
param gain[6]   : static = 0.012 in [0.008, 0.016];
param offset[6] : static = 40 in [20, 60];
param spread    : local = 0.1 in [-0.5, 0.5];
param rot[4]    : global = (1, 0, 0, 0);
param t[3]      : global = 0;
param size      : static = 1 in [0.5, 2];
fn angle(k) = gain[k] * (raw[k] - offset[k]);
let seg = [0.045, 0.028, 0.02];
frame palm = transform(frame(origin: (0, 0, 0)),
                       rotation: rotation(quat(rot[0], rot[1], rot[2], rot[3])),
                       translation: (t[0], t[1], t[2]));
frame joint[2][3];
node skin[2][3][4];
for f in 0..2 {
  for k in 0..3 {
    let base = if k == 0 { palm.child(0.02 * f - 0.01, 0.09, 0).rotate_z(spread * (f - 0.5)) }
               else { joint[f][k - 1].child(0, seg[k - 1], 0) };
    joint[f][k] = base.rotate_x(angle(3 * f + k));
    for i in 0..4 {
      skin[f][k][i] = joint[f][k].at(0.008 * cos(i * pi / 2), 0.01 + 0.004 * i,
                                     0.007 * sin(i * pi / 2));
    }
  }
}
node tip[2];
for f in 0..2 { tip[f] = joint[f][2].at(0, seg[2], 0); }
node between = scale(mean(tip[0], tip[1]), size, center: palm.o);
node knuckle[2][2][4];
for f in 0..2 {
  for k in 1..3 {
    for i in 0..4 {
      knuckle[f][k - 1][i] = 0.5 * joint[f][k - 1].at(0.009 * cos(i * pi / 2), seg[k - 1],
                                                       0.008 * sin(i * pi / 2))
                           + 0.5 * joint[f][k].at(0.009 * cos(i * pi / 2), 0,
                                                  0.008 * sin(i * pi / 2));
    }
  }
}
let Y = normalize((-0.34, 0.93, -0.15));
let X = normalize(cross(Y, (0.7, 0, -0.7)));
let Z = cross(X, Y);
let thumb_base = palm.child(-0.03, 0.02, 0).rotate_y(angle(0));
let thumb_own = frame(origin: thumb_base.o, x: thumb_base.at(X.x, X.y, X.z),
                      y: thumb_base.at(Y.x, Y.y, Y.z), z: thumb_base.at(Z.x, Z.y, Z.z));
frame thumb[2];
thumb[0] = thumb_own.rotate_x(angle(1));
thumb[1] = thumb[0].child(0, 0.04, 0).rotate_x(angle(2));
node thumb_skin[2][4];
for k in 0..2 {
  for i in 0..4 {
    thumb_skin[k][i] = thumb[k].at(0.01 * cos(i * pi / 2), 0.02, 0.009 * sin(i * pi / 2));
  }
}
"""


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    path = tmp_path_factory.mktemp("frames") / "two_fingers.dag"
    path.write_text(HAND)
    return load_model(str(path))


def test_every_joint_is_a_turn_and_every_segment_node_is_in_its_frame(hand):
    frames = analyse(hand)
    turns = [f for f in frames.frames if f.kind == "turn"]
    # 6 joints, the 2 spreads of the first joints, the thumb's 3 joints
    assert len(turns) == 11
    # the thumb's first joint turns about its own x, which is no axis of the palm: a
    # basis change makes it e_x; its second joint then turns about e_x without one
    by_name = {f.name: f for f in turns}
    identity = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert by_name["thumb[0]"].basis != identity
    assert by_name["thumb[1]"].basis == identity
    assert by_name["thumb[1]"].turn_axis == (1.0, 0.0, 0.0)
    names = {n.name: i for i, n in enumerate(hand.nodes)}
    for f in range(2):
        for k in range(3):
            for i in range(4):
                placed = frames.of(names[f"skin[{f}][{k}][{i}]"])
                assert placed is not None
                assert frames.frames[placed[0]].kind == "turn"
    # the scaled midpoint is no frame's
    assert frames.of(names["between"]) is None
    # a knuckle's skin is a blend of its two segments' frames
    for f in range(2):
        for k in range(2):
            for i in range(4):
                blend = frames.blend_of(names[f"knuckle[{f}][{k}][{i}]"])
                assert blend is not None and len(blend[0]) == 2
    for k in range(2):
        for i in range(4):
            assert frames.of(names[f"thumb_skin[{k}][{i}]"]) is not None


def test_the_quaternion_rotation_is_proven_and_other_matrices_are_not(tmp_path):
    src = """
model mats;
param q[4] : global = (1, 0, 0, 0);
param s : global = 1;
let R = rotation(quat(q[0], q[1], q[2], q[3]));
node a = transform(fixed(1, 2, 3), rotation: R, translation: (0, 0, 0));
node b = transform(fixed(1, 2, 3), rotation: s * R, translation: (0, 0, 0));
node c = transform(fixed(1, 2, 3), rotation: mat3((1, s, 0), (0, 1, 0), (0, 0, 1)),
                   translation: (0, 0, 0));
node d = transform(fixed(1, 2, 3), rotation: transpose(R) * R, translation: (0, 0, 0));
"""
    (tmp_path / "mats.dag").write_text(src)
    m = load_model(str(tmp_path / "mats.dag"))
    rot = _Rotations(m)
    by_name = {n.name: n.dep for n in m.nodes}
    assert rot.is_rotation(by_name["a"].R)
    assert not rot.is_rotation(by_name["b"].R)      # a scaled rotation
    assert not rot.is_rotation(by_name["c"].R)      # a shear
    assert rot.is_rotation(by_name["d"].R)          # the identity, as a product


def test_frames_and_seeds_make_less_code(hand):
    def ops(options):
        g = generate(hand, "dag_models", options)
        return g.stats["ops_after"]
    plain = ops(Options(frames=False, seeds=False))
    assert ops(Options(frames=False)) < plain
    assert ops(Options(pose_spin=False)) < ops(Options(frames=False))
    # the pose's rotation derivatives from the positions, not through the chain (the
    # joint angles' too: on the benchmark's hand, test_the_benchmark_hand_...)
    assert ops(Options(joint_spin=False)) < ops(Options(pose_spin=False))


@needs_cxx
@pytest.mark.parametrize("options", [Options(), Options(frames=False), Options(seeds=False),
                                     Options(frames=False, seeds=False),
                                     Options(pose_spin=False), Options(joint_spin=False),
                                     Options(seeds=False, joint_spin=False)],
                         ids=["default", "no-frames", "no-seeds", "neither", "no-pose-spin",
                              "no-joint-spin", "no-seeds-no-joint-spin"])
def test_frame_chains_match_the_reference(hand, options, tmp_path):
    exe = harness.build(hand, str(tmp_path), opt="-O0", options=options)
    rng = random.Random(5)
    qs = [[p.default for p in hand.params]]
    for _ in range(3):
        qs.append([rng.uniform(p.lo, p.hi) if p.lo is not None else
                   p.default + rng.uniform(-0.5, 0.5) for p in hand.params])
    check_against_reference(hand, harness.run(exe, qs), qs)


@needs_cxx
def test_a_pose_read_in_the_chain_keeps_its_derivatives_in_the_frames(tmp_path):
    # a spread that also reads the pose's quaternion: dp/dq is no longer w x (p - t), so
    # the frames carry the quaternion's derivatives as before, and the code still agrees
    src = HAND.replace("rotate_z(spread * (f - 0.5))",
                       "rotate_z(spread * (f - 0.5) + 0.2 * rot[1])")
    assert src != HAND
    (tmp_path / "two_fingers.dag").write_text(src)
    model = load_model(str(tmp_path / "two_fingers.dag"))
    ops = [generate(model, "dag_models", Options(pose_spin=s)).stats["ops_after"]
           for s in (True, False)]
    assert ops[0] == ops[1]
    exe = harness.build(model, str(tmp_path / "gen"), opt="-O0")
    rng = random.Random(11)
    qs = [[rng.uniform(p.lo, p.hi) if p.lo is not None else
           p.default + rng.uniform(-0.5, 0.5) for p in model.params] for _ in range(3)]
    check_against_reference(model, harness.run(exe, qs), qs)


@needs_cxx
def test_joints_in_the_world_take_their_derivatives_from_the_positions(tmp_path):
    # no pose: the chains hang from the world frame, each joint's derivative z x (p - o)
    src = HAND.replace("""transform(frame(origin: (0, 0, 0)),
                       rotation: rotation(quat(rot[0], rot[1], rot[2], rot[3])),
                       translation: (t[0], t[1], t[2]))""", "frame(origin: (0.1, 0, 0))")
    assert src != HAND
    (tmp_path / "two_fingers.dag").write_text(src)
    model = load_model(str(tmp_path / "two_fingers.dag"))
    # the joints' derivatives from the positions without a pose too (4 nodes a segment
    # are too few for it to save operations here)
    code = [generate(model, "dag_models", Options(joint_spin=s)).files for s in (True, False)]
    assert code[0] != code[1]
    exe = harness.build(model, str(tmp_path / "gen"), opt="-O0")
    rng = random.Random(13)
    qs = [[rng.uniform(p.lo, p.hi) if p.lo is not None else
           p.default + rng.uniform(-0.5, 0.5) for p in model.params] for _ in range(3)]
    check_against_reference(model, harness.run(exe, qs), qs)


@needs_cxx
def test_the_benchmark_hand_matches_the_reference(tmp_path):
    from hand_model import write_hand_model
    model = load_model(write_hand_model(str(tmp_path / "model")))
    assert sum(1 for n in range(len(model.nodes)) if analyse(model).of(n)) > 500
    # 21 or 22 nodes a segment: the joints' derivatives from the positions save work
    ops = [generate(model, "dag_models", Options(joint_spin=s)).stats["ops_after"]
           for s in (True, False)]
    assert ops[0] < ops[1]
    exe = harness.build(model, str(tmp_path / "gen"), opt="-O0")
    rng = random.Random(7)
    qs = [[p.default for p in model.params]]
    qs.append([rng.uniform(p.lo, p.hi) if p.lo is not None else
               p.default + rng.uniform(-0.5, 0.5) for p in model.params])
    check_against_reference(model, harness.run(exe, qs), qs)


# A ring of skin over a joint, each node the mean of its two frames' points: the points
# at k = 0 and 4 lie on the joint's axis, so that they are in both frames, and the
# analysis finds them in the turned one alone.
RING = """
model ring_on_axis;
param a : global = 0.3 in [-1, 1];
param b : global = 0.2 in [-1, 1];
param w : static = 1 in [0.5, 2];
frame base = frame(origin: (0, 0, 0)).rotate_z(b);
frame seg = base.rotate_x(a * w);
node ring[8];
for k in 0..8 {
  ring[k] = 0.5 * base.at(cos(k * pi / 4), 0, sin(k * pi / 4))
          + 0.5 * seg.at(cos(k * pi / 4), 0, sin(k * pi / 4));
}
"""


def _looped(model, options=Options()) -> dict:
    """Output node name -> the number of members of the loop that computes it (absent:
    straight-line)."""
    prog = build_program(model, options)
    out = {}
    for u in prog.units:
        if isinstance(u, LoopUnit):
            for r in u.body.members:
                out[model.nodes[r].name] = len(u.body.members)
    return {model.nodes[r].name: out[model.nodes[r].name] for r in model.outputs
            if model.nodes[r].name in out}


@needs_cxx
def test_a_ring_point_on_the_joint_axis_is_computed_in_its_rings_loop(tmp_path):
    (tmp_path / "ring_on_axis.dag").write_text(RING)
    model = load_model(str(tmp_path / "ring_on_axis.dag"))
    frames = analyse(model)
    names = {n.name: i for i, n in enumerate(model.nodes)}
    on_axis = frames.blend_of(names["ring[0]"])
    # a blend of the ring's two frames, with weight 0 in the one it is not in
    assert on_axis is not None and [w for _, w, _ in on_axis[0]] == [0.0, 1.0]
    assert _looped(model) == {f"ring[{k}]": 8 for k in range(8)}
    rng = random.Random(17)
    qs = [[p.default for p in model.params]]
    qs += [[rng.uniform(p.lo, p.hi) for p in model.params] for _ in range(3)]
    # in the loop, and straight-line (no loops: the blend's zero weights fold away)
    for name, options in (("loop", Options()), ("straight", Options(loop_min=0))):
        exe = harness.build(model, str(tmp_path / name), opt="-O0", options=options)
        check_against_reference(model, harness.run(exe, qs), qs)


def test_every_surface_node_of_the_glove_hand_is_computed_in_a_loop():
    model = load_model(os.path.join(ROOT, "models", "hand", "hand.dag"))
    looped = _looped(model)
    assert sorted(set(n.name for n in model.nodes if n.normal) - set(looped)) == []
    # the four palm nodes that move with half the arch: a loop of their own
    assert {looped[f"palm_skin[{s}][{r}][3]"] for s in range(2) for r in (1, 2)} == {4}
    # each finger's ring at its base joint, the point on the joint's axis included
    assert {looped[f"skin[{d}][0][{k}]"] for d in range(1, 5) for k in range(8)} == {8}


@pytest.fixture(scope="module")
def glove_hand(tmp_path_factory):
    """models/hand built with the test driver: (model, executable)."""
    model = load_model(os.path.join(ROOT, "models", "hand", "hand.dag"))
    return model, harness.build(model, str(tmp_path_factory.mktemp("glove_hand")), opt="-O1")


FAR = (4800.0, -4900.0, 4700.0)     # mm: near the bounds of the pose's translation


@needs_cxx
def test_the_glove_hands_derivatives_are_the_same_wherever_it_is(glove_hand):
    # p = t + M f(angles), so every Jacobian column but t's is the same at t = 0 and
    # metres out. Differences of world positions there round to about 1e-12 mm, also in
    # entries that are 0 exactly; the back end took the joints' derivatives from p - o_j
    # until it built every lever from the chain's offsets: 2e-8 in the measure below (the
    # bench's, 1e-6 of a column's largest entry as the floor), against 0 now.
    model, exe = glove_hand
    names = [p.name for p in model.params]
    T = [names.index(f"t[{a}]") for a in range(3)]
    rng = random.Random(23)
    qs = []
    for _ in range(3):
        q = [rng.uniform(p.lo, p.hi) if p.lo is not None else p.default for p in model.params]
        far = list(q)
        for a, i in enumerate(T):
            q[i], far[i] = 0.0, FAR[a]
        qs += [q, far]
    res = harness.run(exe, qs)
    N, P = len(model.outputs), model.num_params
    for k in range(0, len(qs), 2):
        near = res[k]["J"][0].reshape(3 * N, P)
        far = res[k + 1]["J"][0].reshape(3 * N, P)
        for c in range(P):
            if c in T:
                assert np.array_equal(near[:, c], far[:, c])     # 1s and 0s
                continue
            floor = max(1e-6 * np.abs(near[:, c]).max(), 1e-300)
            err = np.abs(far[:, c] - near[:, c]) / np.maximum(np.abs(near[:, c]), floor)
            row = int(err.argmax())
            assert err[row] <= 1e-12, (names[c], model.nodes[model.outputs[row // 3]].name,
                                       err[row])
        moved = (res[k + 1]["P"][0] - res[k]["P"][0]).reshape(N, 3)
        assert np.abs(moved - np.array(FAR)).max() <= 1e-12 * max(FAR)


@needs_cxx
def test_the_forearm_has_no_derivatives_by_the_wrist(glove_hand):
    # The wrist's pitch turns about the forearm frame's own x axis, through its origin:
    # the analysis places those two points in the turn, where they do not move, so the
    # forearm's skin (a combination of the forearm frame's points) has the pose's
    # columns alone, not the wrist's raw value, gain and offset as structural non-zeros.
    model, exe = glove_hand
    names = [p.name for p in model.params]
    row_start, cols = harness.run(exe, [[p.default for p in model.params]])[0]["pattern"]
    fore = [i for i, r in enumerate(model.outputs)
            if model.nodes[r].name.startswith("forearm_skin")]
    assert len(fore) == 16
    got = set()
    for i in fore:
        for row in range(3 * i, 3 * i + 3):
            got |= {names[c] for c in cols[row_start[row]:row_start[row + 1]]}
    assert got == {f"rot[{k}]" for k in range(4)} | {f"t[{a}]" for a in range(3)}
    # the palm does move with the wrist
    palm = next(i for i, r in enumerate(model.outputs)
                if model.nodes[r].name.startswith("palm_skin"))
    assert "raw[20]" in {names[c] for c in cols[row_start[3 * palm]:row_start[3 * palm + 3]]}
