// The face model of models/face/face.dag evaluated by hand: the practical limit of a
// C++ programmer who knows the model. The rotation of the pose and its derivatives
// are computed once per call; then one straight loop over the nodes applies the layers
// in face.dag's order (static shape, brow, smiles, jaw, pose) with their derivatives
// written out analytically, and stores the position and the dense Jacobian row.
//
// Weight columns of hand_data (kNumWeights = 9): face_width, face_height, jaw_width,
// eyes, nose, brow, mouth_left, mouth_right, jaw.
#include <cmath>

#include "bench.h"
#include "hand_data.h"
#include "pose.h"

namespace {
constexpr int P = 16;
// q: brow smile_left smile_right jaw | rot[4] t[3] | face_width face_height
// jaw_width eye_spacing nose_length
enum { kBrow, kSmileL, kSmileR, kJaw, kRot, kT = 8, kFw = 11, kFh, kJw, kEs, kNl };

constexpr double kEyeX = 30.25;
constexpr double kNoseY = -0.866, kNoseZ = 0.5;
constexpr double kBrowY = 8, kBrowZ = 1.5;
constexpr double kSmileX = 6, kSmileY = 4, kSmileZ = -2;
constexpr double kJawAngle = 0.3;
constexpr double kPivotY = -30, kPivotZ = -88;

void Evaluate(const double* q, double* positions, double* jacobian) {
  double R[9], dR[4][9];
  pose::QuatRotationAndDerivatives(q + kRot, R, dR);
  const double t0 = q[kT], t1 = q[kT + 1], t2 = q[kT + 2];
  const double fw1 = q[kFw] - 1, fh1 = q[kFh] - 1, jw1 = q[kJw] - 1;
  const double es = q[kEs] / (2 * kEyeX), nl = q[kNl];
  const double brow = q[kBrow], sl = q[kSmileL], sr = q[kSmileR], jaw = q[kJaw];
  const int n = hand_data::kNumNodes;
  const double* rest = hand_data::kRest;
  const double* weights = hand_data::kWeights;
  for (int i = 0; i < n; ++i) {
    const double* w = weights + 9 * i;
    const double x0 = rest[3 * i], y0 = rest[3 * i + 1], z0 = rest[3 * i + 2];
    // Static shape: x scaled by width, jaw width and eye spacing, y by height, then
    // the nose moves along the dorsum.
    const double s1 = 1 + fw1 * w[0], s3 = 1 + jw1 * w[2], s4 = 1 + es * w[3];
    const double x1 = x0 * s1, x3 = x1 * s3, x = x3 * s4;
    const double dfw = x0 * w[0] * s3 * s4, djw = x1 * w[2] * s4;
    const double des = x3 * w[3] / (2 * kEyeX);
    double dfh_y = y0 * w[1];
    const double wn = w[4], wb = w[5], wl = w[6], wr = w[7];
    // Derivatives of the expressions (and nose, height) before the jaw: y, z parts.
    double dnl_y = wn * kNoseY, dnl_z = wn * kNoseZ;
    double db_y = wb * kBrowY, db_z = wb * kBrowZ;
    const double dl_x = wl * kSmileX, dr_x = -wr * kSmileX;
    double dl_y = wl * kSmileY, dl_z = wl * kSmileZ;
    double dr_y = wr * kSmileY, dr_z = wr * kSmileZ;
    double dfh_z = 0;
    const double px = x + sl * dl_x + sr * dr_x;
    double py = y0 + fh1 * dfh_y + nl * dnl_y + brow * db_y + sl * dl_y + sr * dr_y;
    double pz = z0 + nl * dnl_z + brow * db_z + sl * dl_z + sr * dr_z;
    double dj_y = 0, dj_z = 0;
    if (w[8] != 0) {
      // Jaw: rotation about the x axis through the pivot by 0.3 * jaw * w.
      const double a = kJawAngle * jaw * w[8];
      const double c = std::cos(a), s = std::sin(a);
      const double vy = py - kPivotY, vz = pz - kPivotZ;
      py = kPivotY + vy * c - vz * s;
      pz = kPivotZ + vy * s + vz * c;
      const double da = kJawAngle * w[8];
      dj_y = -da * (vy * s + vz * c);
      dj_z = da * (vy * c - vz * s);
      auto turn = [c, s](double& y, double& z) {
        const double ty = y * c - z * s;
        z = y * s + z * c;
        y = ty;
      };
      dfh_z = dfh_y * s;
      dfh_y *= c;
      turn(dnl_y, dnl_z);
      turn(db_y, db_z);
      turn(dl_y, dl_z);
      turn(dr_y, dr_z);
    }
    // Pose.
    double* out = positions + 3 * i;
    double* J = jacobian + 3 * P * i;
#pragma GCC unroll 3
    for (int r = 0; r < 3; ++r) {
      const double r0 = R[3 * r], r1 = R[3 * r + 1], r2 = R[3 * r + 2];
      double* row = J + P * r;
      out[r] = r0 * px + r1 * py + r2 * pz;
      row[kBrow] = r1 * db_y + r2 * db_z;
      row[kSmileL] = r0 * dl_x + r1 * dl_y + r2 * dl_z;
      row[kSmileR] = r0 * dr_x + r1 * dr_y + r2 * dr_z;
      row[kJaw] = r1 * dj_y + r2 * dj_z;
#pragma GCC unroll 4
      for (int k = 0; k < 4; ++k)
        row[kRot + k] = dR[k][3 * r] * px + dR[k][3 * r + 1] * py + dR[k][3 * r + 2] * pz;
      row[kT] = r == 0;
      row[kT + 1] = r == 1;
      row[kT + 2] = r == 2;
      row[kFw] = r0 * dfw;
      row[kFh] = r1 * dfh_y + r2 * dfh_z;
      row[kJw] = r0 * djw;
      row[kEs] = r0 * des;
      row[kNl] = r1 * dnl_y + r2 * dnl_z;
    }
    out[0] += t0;
    out[1] += t1;
    out[2] += t2;
  }
}

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "hand";
  v.variant = "dense";
  v.eval = Evaluate;
  return v;
}());
}  // namespace
