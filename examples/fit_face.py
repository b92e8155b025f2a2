"""Fit the face model's pose, expression and shape to 2-D landmarks.

    .venv/bin/python examples/fit_face.py

A pinhole camera sees the face's 12 landmarks (nose tip, eye and mouth corners, ...)
of a face with a pose, an expression and a shape that the fit does not know, with
0.3 px of noise. scipy.optimize.least_squares recovers all 16 parameters from the
defaults, with the model's analytic Jacobian (dagc.load compiles the model once and
caches it): each residual's derivative is the projection's 2 x 3 derivative times
the landmark's 3 x P rows of the model's Jacobian. Weak priors on the expression
and shape (12 landmarks give 24 numbers for 16 parameters) and one on the
quaternion's norm keep the problem well posed.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from scipy.optimize import least_squares

import dagc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FACE = os.path.join(ROOT, "models", "face", "face.dag")

FOCAL, CENTRE = 800.0, np.array([320.0, 240.0])   # pixels
NOISE_PX = 0.3
# The priors' widths, in units of each parameter: the expressions and the relative
# shape factors about their range, the shape offsets (mm) a few mm.
PRIOR_SIGMA = {"local": 1.0, "static": 0.5}
PRIOR_SIGMA_MM = 5.0


def project(points: np.ndarray):
    """Pixels of camera-frame points (L, 3) and their derivatives (L, 2, 3)."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    uv = CENTRE + FOCAL * np.stack([x / z, y / z], axis=1)
    d = np.zeros((len(points), 2, 3))
    d[:, 0, 0] = FOCAL / z
    d[:, 0, 2] = -FOCAL * x / z**2
    d[:, 1, 1] = FOCAL / z
    d[:, 1, 2] = -FOCAL * y / z**2
    return uv, d


class LandmarkFit:
    """Residuals and their Jacobian for least_squares: the landmarks' reprojection
    errors in pixels, then the priors."""

    def __init__(self, face: dagc.Model, observed: np.ndarray):
        self.face = face
        self.observed = observed
        self.nodes = np.array(list(face.landmarks.values()))
        self.rot = np.array([face.param_index(f"rot[{i}]") for i in range(4)])
        prior = []
        for i, p in enumerate(face.params):
            if p.kind == "global":
                continue
            sigma = PRIOR_SIGMA_MM if p.default == 0.0 and p.kind == "static" else PRIOR_SIGMA[p.kind]
            prior.append((i, sigma))
        self.prior_index = np.array([i for i, _ in prior])
        self.prior_weight = np.array([1.0 / s for _, s in prior])
        P = face.num_params
        # Output buffers, written in place at every evaluation.
        self.positions = np.empty((face.num_nodes, 3))
        self.jacobian = np.empty((face.num_nodes, 3, P))
        self._q = None

    def _evaluate(self, q):
        if self._q is None or not np.array_equal(q, self._q):
            self.face.evaluate(q, out=(self.positions, self.jacobian))
            self._q = q.copy()

    def residuals(self, q):
        self._evaluate(q)
        uv, _ = project(self.positions[self.nodes])
        prior = (q[self.prior_index] - self.face.defaults[self.prior_index]) * self.prior_weight
        norm = np.sum(q[self.rot] ** 2) - 1.0
        return np.concatenate([(uv - self.observed).ravel(), prior, [norm]])

    def jac(self, q):
        self._evaluate(q)
        _, d = project(self.positions[self.nodes])
        J = np.einsum("lij,ljp->lip", d, self.jacobian[self.nodes]).reshape(-1, len(q))
        prior = np.zeros((len(self.prior_index), len(q)))
        prior[np.arange(len(self.prior_index)), self.prior_index] = self.prior_weight
        norm = np.zeros((1, len(q)))
        norm[0, self.rot] = 2.0 * q[self.rot]
        return np.vstack([J, prior, norm])


def quaternion(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def facing_camera(face, t=(0.0, 0.0, 600.0)):
    """The defaults, turned to face the camera (its +z is into the picture) at t."""
    q = face.defaults.copy()
    q[[face.param_index(f"rot[{i}]") for i in range(4)]] = quaternion([0, 1, 0], np.pi)
    q[[face.param_index(f"t[{i}]") for i in range(3)]] = t
    return q


def synthetic_truth(face, rng):
    """A face the fit does not know: a turned head, an expression, a shape."""
    q = facing_camera(face, t=(25.0, -15.0, 640.0))
    turn = quaternion(rng.normal(size=3), np.deg2rad(12.0))
    rot = [face.param_index(f"rot[{i}]") for i in range(4)]
    q[rot] = quat_mul(turn, q[rot])
    values = {"brow": 0.4, "smile_left": 0.5, "smile_right": 0.3, "jaw": 0.35,
              "face_width": 1.08, "face_height": 0.95, "jaw_width": 1.05,
              "eye_spacing": 2.5, "nose_length": -2.0}
    for name, v in values.items():
        q[face.param_index(name)] = v
    return q


def fit(seed: int = 0, face: dagc.Model | None = None) -> dict:
    face = face or dagc.load(FACE)
    rng = np.random.default_rng(seed)
    truth = synthetic_truth(face, rng)
    p_true, _ = face.evaluate(truth)
    nodes = np.array(list(face.landmarks.values()))
    observed = project(p_true[nodes])[0] + rng.normal(scale=NOISE_PX, size=(len(nodes), 2))

    problem = LandmarkFit(face, observed)
    start = facing_camera(face)
    t0 = time.perf_counter()
    result = least_squares(problem.residuals, start, jac=problem.jac,
                           bounds=(face.lower, face.upper), x_scale="jac", method="trf")
    seconds = time.perf_counter() - t0
    q = result.x
    p_fit, _ = face.evaluate(q)
    uv = project(p_fit[nodes])[0]
    rot = [face.param_index(f"rot[{i}]") for i in range(4)]
    qa, qb = truth[rot] / np.linalg.norm(truth[rot]), q[rot] / np.linalg.norm(q[rot])
    return {
        "result": result, "truth": truth, "q": q, "seconds": seconds, "problem": problem,
        "rms_px": float(np.sqrt(np.mean(np.sum((uv - observed) ** 2, axis=1)))),
        "rms_true_px": float(np.sqrt(np.mean(np.sum((uv - project(p_true[nodes])[0]) ** 2,
                                                   axis=1)))),
        "rotation_error_deg": float(np.rad2deg(2 * np.arccos(min(1.0, abs(qa @ qb))))),
        "translation_error_mm": float(np.linalg.norm(q[rot[0] + 4:rot[0] + 7]
                                                     - truth[rot[0] + 4:rot[0] + 7])),
        "landmark_error_mm": float(np.max(np.linalg.norm(p_fit[nodes] - p_true[nodes], axis=1))),
    }


def main() -> int:
    t0 = time.perf_counter()
    face = dagc.load(FACE)
    print(f"dagc.load: {face} in {time.perf_counter() - t0:.2f} s")
    out = fit(face=face)
    r = out["result"]
    print(f"least_squares: {r.message} ({r.nfev} evaluations, {r.njev} Jacobians, "
          f"{out['seconds'] * 1e3:.1f} ms)")
    print(f"reprojection RMS {out['rms_px']:.3f} px (noise {NOISE_PX} px; to the noiseless "
          f"landmarks {out['rms_true_px']:.3f} px)")
    print(f"pose error: rotation {out['rotation_error_deg']:.2f} deg, translation "
          f"{out['translation_error_mm']:.1f} mm; landmarks in 3-D within "
          f"{out['landmark_error_mm']:.1f} mm")
    print(f"{'parameter':<12} {'true':>9} {'fitted':>9}")
    for p, t, q in zip(face.params, out["truth"], out["q"]):
        print(f"{p.name:<12} {t:9.3f} {q:9.3f}")
    return 0 if r.success else 1


if __name__ == "__main__":
    sys.exit(main())
