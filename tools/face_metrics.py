"""The figures of tools/face-bench against a reference of landmarks (issue 21).

Plain Python (no numpy), so the bench runs on any python3 and the test on the project's.

- NME of a frame: the mean of the six landmarks' pixel errors over the distance between
  the reference's outer eye corners.
- A landmark's offset in the face's own axes: the error vector (tracker - reference)
  decomposed along the reference's eye line (from the subject's right outer eye corner to
  the left one, i.e. towards the image's right for a frontal face) and across it (the
  eye line turned by 90 degrees towards the chin: positive is *down* the face), both in
  eye distances. Averaged over frames it says where a landmark sits on the face, not
  where the face is in the picture.
"""
import math

NAMES = ["nose_tip", "right_eye_outer", "left_eye_outer", "mouth_right", "mouth_left", "chin"]


def eye_axes(ref):
    """Unit vectors along the reference's eye line and down the face, and the eye distance."""
    r, l = ref["right_eye_outer"], ref["left_eye_outer"]
    dx, dy = l[0] - r[0], l[1] - r[1]
    d = math.hypot(dx, dy)
    along = (dx / d, dy / d)
    # Image y points down; the eye line turned by +90 degrees in image coordinates
    # (x, y) -> (-y, x) points from the eyes towards the mouth.
    down = (-along[1], along[0])
    return along, down, d


def frame_errors(track, ref):
    """NME and the per-landmark (along, down) offsets of one frame, in eye distances."""
    along, down, d = eye_axes(ref)
    errs, offs = [], {}
    for k in NAMES:
        ex = track[k][0] - ref[k][0]
        ey = track[k][1] - ref[k][1]
        errs.append(math.hypot(ex, ey))
        offs[k] = ((ex * along[0] + ey * along[1]) / d, (ex * down[0] + ey * down[1]) / d)
    return sum(errs) / len(errs) / d, offs


def percentile(values, q):
    """The q-th percentile (0..100) by linear interpolation between order statistics."""
    v = sorted(values)
    if not v:
        return None
    pos = (len(v) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def pearson(xs, ys):
    n = len(xs)
    if n < 3:
        return None
    mx, my = sum(xs) / n, sum(ys) / n
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    sxx = sum((x - mx) ** 2 for x in xs)
    syy = sum((y - my) ** 2 for y in ys)
    if sxx == 0 or syy == 0:
        return None
    return sxy / math.sqrt(sxx * syy)


def compare(track, reference, reference_keys=None):
    """Tracker records against reference records (both lists of JSON-lines dicts, by frame).

    Frames counted: those where the reference finds a face. Tracked fraction: of those,
    the frames the tracker reports "tracking". NME and offsets over the frames both have.
    The jaw's correlation is with the reference's inner-lip gap over the eye distance.
    `reference_keys` maps a landmark to another point of the reference to compare it with
    (e.g. {"nose_tip": "nose_mesh_1"}).
    """
    swap = reference_keys or {}
    by_frame = {d["frame"]: d for d in track}
    nmes, jaws, gaps = [], [], []
    offsets = {k: [] for k in NAMES}
    with_face = 0
    for ref in reference:
        if ref.get("status") != "face":
            continue
        with_face += 1
        t = by_frame.get(ref["frame"])
        if not t or t.get("status") != "tracking":
            continue
        ref_lm = dict(ref["landmarks"], **{k: ref["landmarks"][v] for k, v in swap.items()})
        nme, offs = frame_errors(t["landmarks"], ref_lm)
        nmes.append(nme)
        for k in NAMES:
            offsets[k].append(offs[k])
        if "jaw" in t.get("params", {}) and "lip_gap" in ref:
            jaws.append(t["params"]["jaw"])
            gaps.append(ref["lip_gap"] / eye_axes(ref["landmarks"])[2])
    mean = (lambda v: sum(v) / len(v)) if nmes else (lambda v: None)
    return {
        "frames": len(reference),
        "frames_with_face": with_face,
        "frames_compared": len(nmes),
        "tracked_fraction": len(nmes) / with_face if with_face else None,
        "nme_mean": mean(nmes),
        "nme_median": percentile(nmes, 50),
        "nme_p90": percentile(nmes, 90),
        "offset": {k: [mean([o[0] for o in v]), mean([o[1] for o in v])]
                   for k, v in offsets.items()},
        "jaw_lip_gap_r": pearson(jaws, gaps),
        "per_frame_nme": nmes,
    }
