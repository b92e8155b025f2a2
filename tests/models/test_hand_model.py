"""The hand model (models/hand) through the reference evaluator: a closed outward surface,
every sensor moving what it should, the calibration formula, the landmarks, and the
geometry read from the data files (another hand is another table)."""
import csv
import math
import os
import shutil

import numpy as np
import pytest

from dagc.evaluate import evaluate
from dagc.frontend import load_model

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HAND = os.path.join(ROOT, "models", "hand")

SENSORS = ["thumb_roll", "thumb_mcp", "thumb_ip", "thumb_abduction",
           "index_mcp", "index_pip", "index_dip",
           "middle_mcp", "middle_pip", "middle_dip", "middle_index_abduction",
           "ring_mcp", "ring_pip", "ring_dip", "ring_middle_abduction",
           "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_ring_abduction",
           "palm_arch", "wrist_pitch", "wrist_yaw"]
DIGITS = ["thumb", "index", "middle", "ring", "pinky"]


@pytest.fixture(scope="module")
def hand():
    return load_model(os.path.join(HAND, "hand.dag"))


def q_of(m):
    return np.array([p.default for p in m.params], dtype=float)


def with_angles(m, degrees):
    """q with sensor k at the raw value of `degrees[k]` under the default calibration."""
    q = np.array([p.default for p in m.params], dtype=float)
    for k, a in degrees.items():
        g = q[m.param_index(f"gain[{k}]")]
        o = q[m.param_index(f"offset[{k}]")]
        q[m.param_index(f"raw[{k}]")] = o + math.radians(a) / g
    return q


def positions(m, q):
    p, _ = evaluate(m, q)
    return np.asarray(p).reshape(-1, 3)


def landmark(m, name):
    return next(l.node for l in m.landmarks if l.name == name)


def test_parameters(hand):
    names = [p.name for p in hand.params]
    kinds = {p.name: p.kind for p in hand.params}
    for k in range(22):
        assert kinds[f"raw[{k}]"] == "global"
        assert kinds[f"gain[{k}]"] == "static"
        assert kinds[f"offset[{k}]"] == "static"
    assert [n for n in names if n.startswith("rot[") or n.startswith("t[")] == \
        ["rot[0]", "rot[1]", "rot[2]", "rot[3]", "t[0]", "t[1]", "t[2]"]
    assert all(kinds[f"cross[{j}]"] == "static" for j in range(8))
    assert kinds["dip_coupling"] == "static"
    assert 150 <= len(hand.outputs) <= 400  # a few hundred nodes


def test_closed_outward_surface(hand):
    """Every edge is shared by exactly two triangles, in opposite directions, and each
    closed piece (forearm, palm, digits) encloses a positive volume (outward normals)."""
    tris = [tuple(t) for t in hand.triangles]
    directed = {}
    for a, b, c in tris:
        for e in ((a, b), (b, c), (c, a)):
            directed[e] = directed.get(e, 0) + 1
    assert all(n == 1 for n in directed.values()), "an edge used twice in one direction"
    assert all((b, a) in directed for (a, b) in directed), "an edge with one triangle"
    p = positions(hand, q_of(hand))
    # Pieces: connected components of the triangles.
    parent = list(range(len(p)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for a, b, c in tris:
        parent[find(b)] = find(a)
        parent[find(c)] = find(a)
    volume = {}
    for a, b, c in tris:
        v = np.dot(p[a], np.cross(p[b], p[c])) / 6.0
        volume[find(a)] = volume.get(find(a), 0.0) + v
    assert len(volume) == 7  # forearm, palm, five digits
    assert all(v > 1000.0 for v in volume.values()), volume  # mm^3, outward


def node_positions(m, q):
    """Positions by node name."""
    p = positions(m, q)
    return {m.nodes[o].name: p[i] for i, o in enumerate(m.outputs)}


def test_digit_widths_are_the_tables(hand):
    """Each ring of a digit is as wide as hand_digits.csv says (widths 0..3 across, times
    the thickness from the back to the pad), flat and with every joint bent: a ring at a
    joint is the mean of the two frames that meet there, which keeps its width across
    the joint's axis."""
    with open(os.path.join(HAND, "hand_digits.csv")) as f:
        rows = list(csv.DictReader(f))
    bent = {k: 60 for k in (1, 2, 4, 5, 6, 7, 8, 9, 11, 12, 13, 15, 16, 17)}
    for angles in ({}, bent):
        at = node_positions(hand, with_angles(hand, angles))
        for d, row in enumerate(rows):
            for r in range(4):
                width = float(row[f"width{r}"])
                across = np.linalg.norm(at[f"skin[{d}][{r}][0]"] - at[f"skin[{d}][{r}][4]"])
                assert across == pytest.approx(width, rel=1e-9), (row["digit"], r, angles)
                if not angles:
                    deep = np.linalg.norm(at[f"skin[{d}][{r}][2]"] - at[f"skin[{d}][{r}][6]"])
                    assert deep == pytest.approx(float(row["thickness"]) * width, rel=1e-9)


def test_every_sensor_moves_the_hand(hand):
    """Each of the 22 raw values moves some nodes, and so do its gain and offset (at a
    pose with every joint away from 0)."""
    q = with_angles(hand, {k: 10 + k for k in range(22)})
    q[hand.param_index("cross[0]")] = 0.1
    _, jac = evaluate(hand, q)
    jac = np.asarray(jac)
    for k, name in enumerate(SENSORS):
        for p in (f"raw[{k}]", f"gain[{k}]", f"offset[{k}]"):
            col = jac[:, hand.param_index(p)]
            assert np.abs(col).max() > 1e-6, f"{p} ({name}) moves nothing"


def test_flexion_curls_towards_the_palm(hand):
    """Positive angles: fingers curl palmwards (-z), spread apart, the wrist bends
    palmwards; the flat hand is flat."""
    flat = positions(hand, with_angles(hand, {}))
    tip = {d: flat[landmark(hand, f"{d}_tip")] for d in DIGITS}
    assert all(abs(tip[d][2]) < 20 for d in DIGITS[1:])
    bent = positions(hand, with_angles(hand, {4: 90}))
    assert bent[landmark(hand, "index_tip")][2] < tip["index"][2] - 60
    spread = positions(hand, with_angles(hand, {10: 20, 14: 20, 18: 20}))
    assert spread[landmark(hand, "index_tip")][0] < tip["index"][0] - 10  # towards the thumb
    assert spread[landmark(hand, "pinky_tip")][0] > tip["pinky"][0] + 10
    wrist = positions(hand, with_angles(hand, {20: 40}))
    assert wrist[landmark(hand, "middle_tip")][2] < tip["middle"][2] - 50


def test_angle_formula_and_dip_coupling(hand):
    """A joint turns by gain * (raw - offset): the same hand at (raw, gain) and at
    (raw', gain') of the same angle; a DIP follows its PIP by dip_coupling."""
    q1 = with_angles(hand, {5: 40})
    q2 = q1.copy()
    q2[hand.param_index("gain[5]")] *= 2
    q2[hand.param_index("raw[5]")] = q2[hand.param_index("offset[5]")] + \
        (q1[hand.param_index("raw[5]")] - q1[hand.param_index("offset[5]")]) / 2
    assert np.allclose(positions(hand, q1), positions(hand, q2))
    # dip_coupling 0.5 with the DIP sensor at its offset = the DIP at half the PIP.
    q3 = with_angles(hand, {5: 40})
    q3[hand.param_index("dip_coupling")] = 0.5
    q4 = with_angles(hand, {5: 40, 6: 20})
    assert np.allclose(positions(hand, q3), positions(hand, q4))


def test_pose_is_rigid(hand):
    q = with_angles(hand, {4: 30, 0: 40})
    a = positions(hand, q)
    q[hand.param_index("rot[0]")] = math.cos(0.3)
    q[hand.param_index("rot[2]")] = math.sin(0.3)
    q[hand.param_index("t[0]")] = 100
    b = positions(hand, q)
    da = np.linalg.norm(a[:, None] - a[None, :10], axis=2)
    db = np.linalg.norm(b[:, None] - b[None, :10], axis=2)
    assert np.allclose(da, db)


def test_jacobian_matches_finite_differences(hand):
    q = with_angles(hand, {0: 40, 1: 20, 3: 20, 4: 30, 5: 40, 10: 10, 14: 8, 19: 15, 20: 10})
    q[hand.param_index("cross[3]")] = 0.1
    _, jac = evaluate(hand, q)
    jac = np.asarray(jac)
    rng = np.random.default_rng(3)
    for j in rng.choice(len(q), 12, replace=False):
        h = 1e-6 * max(1.0, abs(q[j]))
        a = q.copy(); a[j] += h
        b = q.copy(); b[j] -= h
        fd = (positions(hand, a) - positions(hand, b)).reshape(-1) / (2 * h)
        assert np.allclose(jac[:, j], fd, atol=1e-4 * max(1.0, np.abs(fd).max())), \
            hand.params[j].name


def test_landmarks(hand):
    names = {l.name for l in hand.landmarks}
    for d in DIGITS:
        assert f"{d}_tip" in names and f"{d}_pad" in names
    assert [l.name for l in hand.lods] == ["pads"]


def test_another_hand_is_another_table(tmp_path, hand):
    """The geometry lives in the CSV tables: longer fingers in hand_digits.csv make a
    longer hand with the same .dag."""
    copy = tmp_path / "hand"
    shutil.copytree(HAND, copy)
    with open(copy / "hand_digits.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for c in ("len0", "len1", "len2"):
            r[c] = str(float(r[c]) * 1.2)
    with open(copy / "hand_digits.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    longer = load_model(str(copy / "hand.dag"))
    a = positions(hand, q_of(hand))
    b = positions(longer, q_of(longer))
    index = [r for r in rows if r["digit"] == "index"][0]
    base = np.array([float(index["x"]), float(index["y"]), float(index["z"])])
    length = np.linalg.norm(a[landmark(hand, "index_tip")] - base)
    length_b = np.linalg.norm(b[landmark(longer, "index_tip")] - base)
    assert length_b == pytest.approx(1.2 * length, rel=1e-6)
