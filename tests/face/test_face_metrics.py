"""tools/face_metrics.py (tools/face-bench's figures against a reference) on hand-made cases."""
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools"))
import face_metrics as fm  # noqa: E402


def face(**moved):
    """A frontal face, eyes 40 px apart; `moved` shifts named landmarks by (dx, dy)."""
    lm = {"nose_tip": [120, 130], "right_eye_outer": [100, 100], "left_eye_outer": [140, 100],
          "mouth_right": [108, 150], "mouth_left": [132, 150], "chin": [120, 175]}
    for k, (dx, dy) in moved.items():
        lm[k] = [lm[k][0] + dx, lm[k][1] + dy]
    return lm


def test_nme_and_offsets_of_a_frontal_face():
    nme, offs = fm.frame_errors(face(nose_tip=(0, -8), chin=(6, 0)), face())
    assert math.isclose(nme, (8 + 6) / 6 / 40)
    assert offs["nose_tip"] == (0.0, -0.2)   # 8 px up the face: -0.2 eye distances down
    assert offs["chin"] == (0.15, 0.0)       # towards the subject's left eye
    assert offs["mouth_left"] == (0.0, 0.0)


def test_offsets_are_in_the_faces_axes_not_the_images():
    # The face turned by 90 degrees in the picture: the eye line points down the image
    # (subject's right eye above the left one), so the chin is on the image's left.
    ref = {"right_eye_outer": [0, 0], "left_eye_outer": [0, 10], "nose_tip": [-5, 5],
           "mouth_right": [-10, 2], "mouth_left": [-10, 8], "chin": [-15, 5]}
    trk = dict(ref, nose_tip=[-3, 5], chin=[-15, 6])
    nme, offs = fm.frame_errors(trk, ref)
    assert math.isclose(nme, 3 / 6 / 10)
    assert offs["nose_tip"] == (0.0, -0.2)   # towards the image's right: up this face
    assert offs["chin"] == (0.1, 0.0)        # down the image: along the eye line


def test_compare_counts_frames_where_the_reference_has_a_face():
    ref = [{"frame": 0, "status": "none"},
           {"frame": 1, "status": "face", "landmarks": face(), "lip_gap": 4.0},
           {"frame": 2, "status": "face", "landmarks": face(), "lip_gap": 8.0},
           {"frame": 3, "status": "face", "landmarks": face(), "lip_gap": 0.0},
           {"frame": 4, "status": "face", "landmarks": face(), "lip_gap": 2.0}]
    trk = [{"frame": 0, "status": "tracking", "landmarks": face(), "params": {"jaw": 9}},
           {"frame": 1, "status": "tracking", "landmarks": face(chin=(0, 12)),
            "params": {"jaw": 0.2}},
           {"frame": 2, "status": "tracking", "landmarks": face(), "params": {"jaw": 0.4}},
           {"frame": 3, "status": "tracking", "landmarks": face(), "params": {"jaw": 0.0}},
           {"frame": 4, "status": "lost"}]
    r = fm.compare(trk, ref)
    assert r["frames_with_face"] == 4 and r["frames_compared"] == 3
    assert math.isclose(r["tracked_fraction"], 0.75)
    assert math.isclose(r["nme_mean"], 12 / 6 / 40 / 3)
    assert r["nme_median"] == 0.0
    assert math.isclose(r["offset"]["chin"][1], 0.3 / 3)
    assert math.isclose(r["jaw_lip_gap_r"], 1.0)   # jaw proportional to the gap


def test_percentile_and_pearson():
    assert fm.percentile([3, 1, 2, 4, 5, 6, 7, 8, 9, 10], 90) == 9.1
    assert math.isclose(fm.pearson([1, 2, 3], [3, 2, 1]), -1.0)
    assert fm.pearson([1, 1, 1], [1, 2, 3]) is None


def test_compare_with_another_reference_point():
    # The reference's nose_mesh_1 sits 4 px under its nose_tip: against it the tracker's
    # nose tip (on the reference's nose_tip) is 0.1 eye distances up the face.
    lm = dict(face(), nose_mesh_1=[120, 134])
    ref = [{"frame": 0, "status": "face", "landmarks": lm, "lip_gap": 1.0}]
    trk = [{"frame": 0, "status": "tracking", "landmarks": face(), "params": {}}]
    assert fm.compare(trk, ref)["nme_mean"] == 0.0
    r = fm.compare(trk, ref, {"nose_tip": "nose_mesh_1"})
    assert math.isclose(r["nme_mean"], 4 / 6 / 40)
    assert r["offset"]["nose_tip"] == [0.0, -0.1]
