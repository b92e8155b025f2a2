"""The face model's data: models/face/generate.py, the mesh and its data files.

(a) The checked-in files are exactly what generate.py writes (so they are reproducible).
(b) Mesh sanity on the checked-in (fine) mask and on the coarse one generated into a
    temporary directory: manifold and consistently oriented, no degenerate triangles,
    facing +z, mirror-symmetric, landmarks where they are named, weight maps in [0, 1]
    and zero where the regions end, plausible adult proportions (millimetres).
"""

import csv
import difflib
import json
import math
import os
import re
import shutil
import subprocess
import sys
from collections import Counter

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FACE = os.path.join(ROOT, "models", "face")
GENERATOR = os.path.join(FACE, "generate.py")
DATA_FILES = ["face.obj", "face_regions.csv", "face_landmarks.csv", "face_lod.csv"]
LANDMARKS = ["nose_tip", "right_eye_outer", "left_eye_outer", "mouth_right", "mouth_left",
             "chin", "right_eye_inner", "left_eye_inner", "right_brow", "left_brow",
             "upper_lip", "lower_lip"]
COLUMNS = ["brow", "mouth_left", "mouth_right", "jaw", "face_width", "face_height",
           "nose", "eyes", "jaw_width"]
# Maps of regions inside the face: 0 on the whole outline of the mask.
INTERIOR_MAPS = ["brow", "mouth_left", "mouth_right", "eyes", "nose"]


def run_generator(out, resolution):
    subprocess.run([sys.executable, GENERATOR, "--out", str(out), "--resolution", resolution],
                   check=True, capture_output=True, text=True)


@pytest.fixture(scope="module")
def fine_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("face_fine")
    run_generator(out, "fine")
    return str(out)


@pytest.fixture(scope="module")
def coarse_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("face_coarse")
    run_generator(out, "coarse")
    return str(out)


class Face:
    """A mask and its data files, read from one directory."""

    def __init__(self, directory):
        self.dir = directory
        self.v, self.f = [], []
        with open(os.path.join(directory, "face.obj")) as fh:
            for line in fh:
                p = line.split()
                if p and p[0] == "v":
                    self.v.append(tuple(float(t) for t in p[1:4]))
                elif p and p[0] == "f":
                    self.f.append(tuple(int(t.split("/")[0]) - 1 for t in p[1:]))
        with open(os.path.join(directory, "face_regions.csv")) as fh:
            rows = list(csv.reader(fh))
        self.columns = rows[0]
        self.weights = {c: [0.0] * len(self.v) for c in self.columns[1:]}
        self.region_rows = rows[1:]
        for r in rows[1:]:
            for c, cell in zip(self.columns[1:], r[1:]):
                self.weights[c][int(r[0])] = float(cell) if cell else 0.0
        with open(os.path.join(directory, "face_landmarks.csv")) as fh:
            rows = list(csv.reader(fh))
        self.landmark_header = rows[0]
        self.landmarks = {name: int(idx) for name, idx in rows[1:]}
        with open(os.path.join(directory, "face_lod.csv")) as fh:
            rows = list(csv.reader(fh))
        self.lod_header = rows[0]
        self.lod = {int(r[0]) for r in rows[1:] if r[1] and float(r[1]) != 0.0}
        self.lod_rows = len(rows) - 1

    def mirror(self):
        key = {v: i for i, v in enumerate(self.v)}
        return [key.get((-x if x != 0.0 else 0.0, y, z)) for (x, y, z) in self.v]

    def boundary_loops(self):
        directed = {(t[k], t[(k + 1) % 3]) for t in self.f for k in range(3)}
        nxt = {a: b for (a, b) in directed if (b, a) not in directed}
        loops, seen = [], set()
        for s in sorted(nxt):
            if s not in seen:
                loop, u = [], s
                while u not in seen:
                    seen.add(u)
                    loop.append(u)
                    u = nxt[u]
                loops.append(loop)
        return loops

    def outline(self):
        """The outer boundary: the loop with the largest (positive) area in (x, y)."""
        def area(loop):
            return 0.5 * sum(self.v[a][0] * self.v[b][1] - self.v[b][0] * self.v[a][1]
                             for a, b in zip(loop, loop[1:] + loop[:1]))
        return max(self.boundary_loops(), key=area)


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@pytest.fixture(scope="module", params=["fine", "coarse"])
def face(request, coarse_dir):
    return Face(FACE if request.param == "fine" else coarse_dir)


# ---------------------------------------------------------------------------------
# (a) reproducibility
# ---------------------------------------------------------------------------------
def test_checked_in_files_match_the_generator(fine_dir):
    problems = []
    for name in DATA_FILES:
        with open(os.path.join(FACE, name)) as fh:
            have = fh.read()
        with open(os.path.join(fine_dir, name)) as fh:
            want = fh.read()
        if have != want:
            diff = list(difflib.unified_diff(have.splitlines(), want.splitlines(),
                                             "models/face/" + name, "generate.py output",
                                             lineterm="", n=1))
            problems.append("%s differs from what generate.py writes:\n%s"
                            % (name, "\n".join(diff[:40])))
    assert not problems, ("\n\n".join(problems) +
                          "\n\nrerun: python3 models/face/generate.py")


def test_generator_is_deterministic(coarse_dir, tmp_path):
    run_generator(tmp_path, "coarse")
    for name in DATA_FILES:
        with open(os.path.join(coarse_dir, name)) as a, open(tmp_path / name) as b:
            assert a.read() == b.read(), name


# ---------------------------------------------------------------------------------
# (b) mesh sanity
# ---------------------------------------------------------------------------------
def test_sizes(face):
    n, t = len(face.v), len(face.f)
    if face.dir == FACE:            # the paper's mask: 1101 nodes, 2000 faces
        assert 1000 <= n <= 1250 and 1800 <= t <= 2300, (n, t)
        assert os.path.getsize(os.path.join(FACE, "face.obj")) < 200_000
    else:
        assert 200 <= n <= 600 and t >= 300, (n, t)
    assert all(len(tri) == 3 for tri in face.f)
    used = {i for tri in face.f for i in tri}
    assert used == set(range(n)), "vertices not in any triangle: %s" % sorted(set(range(n)) - used)[:10]


def test_manifold_and_consistently_oriented(face):
    directed = Counter((t[k], t[(k + 1) % 3]) for t in face.f for k in range(3))
    twice = [e for e, c in directed.items() if c > 1]
    assert not twice, "edges used twice in the same direction (orientation flips): %s" % twice[:5]
    undirected = Counter(frozenset(e) for e in directed)
    assert max(undirected.values()) <= 2
    assert all(len(set(t)) == 3 for t in face.f)
    # No pinched vertices: at most one boundary edge leaves each vertex.
    out = Counter(a for (a, b) in directed if (b, a) not in directed)
    assert max(out.values()) == 1, [v for v, c in out.items() if c > 1][:5]
    # One outline and three holes (two eye openings and the mouth).
    assert len(face.boundary_loops()) == 4


def test_no_degenerate_triangles(face):
    worst = min((0.5 * norm(cross(sub(face.v[b], face.v[a]), sub(face.v[c], face.v[a]))), (a, b, c))
                for (a, b, c) in face.f)
    assert worst[0] > 0.05, "degenerate triangle %s (area %g mm^2)" % (worst[1], worst[0])


def test_normals_face_the_viewer(face):
    normals = []
    for (a, b, c) in face.f:
        n = cross(sub(face.v[b], face.v[a]), sub(face.v[c], face.v[a]))
        normals.append(tuple(k / norm(n) for k in n))
    mean_z = sum(n[2] for n in normals) / len(normals)
    assert mean_z > 0.7, mean_z
    front = sum(1 for n in normals if n[2] > 0.0)
    assert front >= 0.99 * len(normals)


def test_mirror_symmetry(face):
    m = face.mirror()
    missing = [face.v[i] for i, j in enumerate(m) if j is None]
    assert not missing, "vertices without a mirror partner: %s" % missing[:5]
    assert all(m[m[i]] == i for i in range(len(m)))
    tris = {frozenset(t) for t in face.f}
    assert all(frozenset(m[i] for i in t) in tris for t in face.f)
    left, right = face.weights["mouth_left"], face.weights["mouth_right"]
    assert all(left[i] == right[m[i]] for i in range(len(m)))
    for c in COLUMNS:
        if c not in ("mouth_left", "mouth_right"):
            w = face.weights[c]
            assert all(w[i] == w[m[i]] for i in range(len(m))), c


def test_proportions(face):
    xs = [v[0] for v in face.v]
    ys = [v[1] for v in face.v]
    lm = {k: face.v[i] for k, i in face.landmarks.items()}
    eyes = math.dist(lm["right_eye_outer"], lm["left_eye_outer"])
    assert 80.0 <= eyes <= 100.0, eyes
    assert 120.0 <= max(xs) - min(xs) <= 160.0
    assert 170.0 <= max(ys) - min(ys) <= 210.0
    inner = math.dist(lm["right_eye_inner"], lm["left_eye_inner"])
    assert 25.0 <= inner <= 40.0, inner
    mouth = math.dist(lm["mouth_right"], lm["mouth_left"])
    assert 40.0 <= mouth <= 60.0, mouth
    assert lm["chin"][1] < lm["lower_lip"][1] < lm["upper_lip"][1] < lm["nose_tip"][1] \
        < lm["left_eye_outer"][1] < lm["left_brow"][1]


# ---------------------------------------------------------------------------------
# Landmarks
# ---------------------------------------------------------------------------------
def test_landmarks_exist_and_are_vertices(face):
    assert face.landmark_header == ["name", "index"]
    for name in LANDMARKS:
        assert name in face.landmarks, name
        assert 0 <= face.landmarks[name] < len(face.v), name


def test_landmarks_where_named(face):
    lm = face.landmarks
    v = face.v
    near_mid = [i for i in range(len(v)) if abs(v[i][0]) < 5.0]
    assert v[lm["nose_tip"]][2] == max(v[i][2] for i in near_mid)
    assert v[lm["nose_tip"]][2] == max(p[2] for p in v), "the nose tip is the most forward point"
    assert v[lm["chin"]][1] == min(v[i][1] for i in near_mid)
    for name in ("nose_tip", "chin", "upper_lip", "lower_lip"):
        assert v[lm[name]][0] == 0.0, name
    m = face.mirror()
    for name in LANDMARKS:
        if name.startswith("left_") or name.endswith("_left"):
            assert v[lm[name]][0] > 0.0, name
            partner = name.replace("left", "right")
            assert v[lm[partner]][0] < 0.0, partner
            assert m[lm[name]] == lm[partner], (name, partner)
    # The mouth corners, eye corners and lip edges are on the openings' edges.
    holes = [set(loop) for loop in face.boundary_loops() if set(loop) != set(face.outline())]
    for name in ("mouth_left", "mouth_right", "upper_lip", "lower_lip", "left_eye_outer",
                 "left_eye_inner", "right_eye_outer", "right_eye_inner"):
        assert any(lm[name] in h for h in holes), name


# ---------------------------------------------------------------------------------
# Weight maps
# ---------------------------------------------------------------------------------
def test_region_table(face):
    assert face.columns[0] == "index"
    for c in COLUMNS:
        assert c in face.columns, c
    assert [int(r[0]) for r in face.region_rows] == list(range(len(face.v)))


def test_weights_in_range_and_not_empty(face):
    for c, w in face.weights.items():
        assert all(0.0 <= x <= 1.0 for x in w), c
        assert max(w) == 1.0, "%s never reaches 1" % c
        assert sum(1 for x in w if x > 0.0) >= 10, c


def test_weights_fall_to_zero_at_the_outline(face):
    outline = face.outline()
    for c in INTERIOR_MAPS:
        w = face.weights[c]
        bad = [i for i in outline if w[i] != 0.0]
        assert not bad, "%s is not 0 on the outline at %s" % (c, bad[:5])
    # The jaw moves as a whole, so its map reaches the lower border of the mask; above the
    # nose tip (the cheeks, temples, forehead) it is 0 on the outline.
    tip_y = face.v[face.landmarks["nose_tip"]][1]
    w = face.weights["jaw"]
    assert all(w[i] == 0.0 for i in outline if face.v[i][1] > tip_y)
    assert w[face.landmarks["chin"]] == 1.0


def test_weights_where_the_regions_are(face):
    lm, w, v = face.landmarks, face.weights, face.v
    assert w["brow"][lm["left_brow"]] == 1.0 and w["brow"][lm["right_brow"]] == 1.0
    assert w["mouth_left"][lm["mouth_left"]] > 0.9 and w["mouth_left"][lm["mouth_right"]] == 0.0
    assert w["jaw"][lm["lower_lip"]] == 1.0 and w["jaw"][lm["upper_lip"]] == 0.0
    assert w["nose"][lm["nose_tip"]] == 1.0
    assert w["eyes"][lm["left_eye_outer"]] == 1.0 and w["eyes"][lm["right_eye_inner"]] == 1.0
    # Expressions leave the places of the others alone.
    for name in ("nose_tip", "left_eye_outer", "left_eye_inner", "upper_lip"):
        assert w["jaw"][lm[name]] == 0.0, name
        assert w["brow"][lm[name]] == 0.0, name
    # jaw: 0 on the upper lip and everything above the mouth corners.
    corner_y = v[lm["mouth_left"]][1]
    above = [i for i in range(len(v)) if v[i][1] > corner_y + 1.0 and abs(v[i][0]) < 25.0]
    assert all(w["jaw"][i] == 0.0 for i in above)
    # Smoothness: along every edge the weights change by at most 0.3 per millimetre.
    for c in ("brow", "mouth_left", "eyes", "nose", "face_width", "face_height", "jaw_width"):
        slope = max(abs(w[c][a] - w[c][b]) / math.dist(v[a], v[b])
                    for t in face.f for a, b in zip(t, t[1:] + t[:1]))
        assert slope < 0.3, (c, slope)


def test_level_of_detail(face):
    assert face.lod_header == ["index", "coarse"]
    assert face.lod_rows == len(face.v)
    assert set(face.landmarks.values()) <= face.lod
    if face.dir == FACE:
        assert 150 <= len(face.lod) <= 600, len(face.lod)
    else:
        assert 40 <= len(face.lod) < len(face.v)
    m = face.mirror()
    assert {m[i] for i in face.lod} == face.lod


# ---------------------------------------------------------------------------------
# The same face.dag compiles with another mesh (no node indices in the model)
# ---------------------------------------------------------------------------------
DAGC = os.path.join(ROOT, ".venv", "bin", "dagc")


@pytest.mark.parametrize("which", ["fine", "coarse"])
def test_face_dag_checks_with_either_mesh(which, coarse_dir, tmp_path):
    src = FACE
    if which == "coarse":
        src = str(tmp_path)
        for name in DATA_FILES:
            shutil.copy(os.path.join(coarse_dir, name), src)
        shutil.copy(os.path.join(FACE, "face.dag"), src)
    r = subprocess.run([DAGC, "check", os.path.join(src, "face.dag")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    data = Face(src)
    assert "%d normal nodes" % len(data.v) in r.stdout, r.stdout
    r = subprocess.run([DAGC, "eval", os.path.join(src, "face.dag"), "--lod", "coarse"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    nodes = json.loads(r.stdout)["nodes"]
    assert sorted(nodes) == sorted("face[%d]" % i for i in data.lod)


def test_face_dag_has_no_node_indices():
    """Everything index-related comes from the data files, so another mesh fits."""
    with open(os.path.join(FACE, "face.dag")) as fh:
        code = "\n".join(line.split("//")[0] for line in fh)
    assert not re.search(r"\bface\s*\[\s*\d", code), "a literal index in face.dag"


def dagc_eval(dag, *settings):
    args = [DAGC, "eval", dag]
    for s in settings:
        args += ["--set", s]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(r.stdout)["positions"]


def test_face_dag_expressions_move_the_right_way():
    dag = os.path.join(FACE, "face.dag")
    f = Face(FACE)
    lm = f.landmarks
    rest = dagc_eval(dag)
    assert all(math.dist(p, v) < 1e-9 for p, v in zip(rest, f.v)), "defaults are the neutral mask"

    jaw = dagc_eval(dag, "jaw=1")
    assert jaw[lm["chin"]][1] < rest[lm["chin"]][1] - 10.0, "jaw=1 moves the chin down"
    assert jaw[lm["lower_lip"]][1] < rest[lm["lower_lip"]][1] - 10.0
    for name in ("upper_lip", "nose_tip", "left_eye_outer", "right_brow"):
        assert jaw[lm[name]] == rest[lm[name]], name

    brow = dagc_eval(dag, "brow=1")
    for name in ("left_brow", "right_brow"):
        assert brow[lm[name]][1] > rest[lm[name]][1] + 5.0, name
    assert brow[lm["chin"]] == rest[lm["chin"]]

    # The smiles are mirror images: smile_left moves node i by (dx, dy, dz) exactly when
    # smile_right moves its mirror partner by (-dx, dy, dz).
    left = dagc_eval(dag, "smile_left=0.7")
    right = dagc_eval(dag, "smile_right=0.7")
    m = f.mirror()
    for i in range(len(rest)):
        dl = [left[i][k] - rest[i][k] for k in range(3)]
        dr = [right[m[i]][k] - rest[m[i]][k] for k in range(3)]
        assert abs(dl[0] + dr[0]) < 1e-9 and abs(dl[1] - dr[1]) < 1e-9 and abs(dl[2] - dr[2]) < 1e-9
    corner = lm["mouth_left"]
    assert left[corner][0] > rest[corner][0] + 2.0 and left[corner][1] > rest[corner][1] + 2.0


@pytest.mark.parametrize("settings", [
    ("jaw=1", "brow=1", "smile_left=1", "smile_right=1"),
    ("brow=-1", "smile_left=-1", "smile_right=-1"),
    ("face_width=0.85", "face_height=0.85", "jaw_width=0.85", "eye_spacing=-5", "nose_length=-6"),
    ("face_width=1.2", "face_height=1.15", "jaw_width=1.2", "eye_spacing=5", "nose_length=6"),
])
def test_face_dag_does_not_fold_at_its_bounds(settings):
    """At the parameters' bounds every triangle still faces the viewer (the mask is a
    height field over x, y before the pose, so a fold would show as a flipped triangle)."""
    p = dagc_eval(os.path.join(FACE, "face.dag"), *settings)
    flipped = [t for t in Face(FACE).f
               if (p[t[1]][0] - p[t[0]][0]) * (p[t[2]][1] - p[t[0]][1])
               - (p[t[1]][1] - p[t[0]][1]) * (p[t[2]][0] - p[t[0]][0]) <= 0.0]
    assert not flipped, "%d triangles flipped, e.g. %s" % (len(flipped), flipped[:3])
