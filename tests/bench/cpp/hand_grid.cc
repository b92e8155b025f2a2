// The benchmark family of tests/bench/grid_model.py evaluated by hand (see
// hand_face.cc): pose rotation and its derivatives once, then one straight loop over
// the nodes: scale by width, brow, left and right pulls, jaw rotation, pose.
//
// Weight columns of hand_data (kNumWeights = 4): brow, left, right, jaw.
#include <cmath>

#include "bench.h"
#include "hand_data.h"
#include "pose.h"

namespace {
constexpr int P = 12;
enum { kWidth, kBrow, kLeft, kRight, kJaw, kRot, kT = 9 };
constexpr double kBrowY = 8, kBrowZ = 1;
constexpr double kPullX = 6, kPullY = 4, kPullZ = -2;
constexpr double kJawAngle = 0.3;
constexpr double kPivotY = -20, kPivotZ = -60;

void Evaluate(const double* q, double* positions, double* jacobian) {
  double R[9], dR[4][9];
  pose::QuatRotationAndDerivatives(q + kRot, R, dR);
  const double width = q[kWidth], brow = q[kBrow], left = q[kLeft], right = q[kRight];
  const double jaw = q[kJaw];
  const int n = hand_data::kNumNodes;
  const double* rest = hand_data::kRest;
  const double* weights = hand_data::kWeights;
  for (int i = 0; i < n; ++i) {
    const double* w = weights + 4 * i;
    const double x0 = rest[3 * i], y0 = rest[3 * i + 1], z0 = rest[3 * i + 2];
    double dw_y = y0, dw_z = z0;
    double db_y = w[0] * kBrowY, db_z = w[0] * kBrowZ;
    const double dl_x = w[1] * kPullX, dr_x = -w[2] * kPullX;
    double dl_y = w[1] * kPullY, dl_z = w[1] * kPullZ;
    double dr_y = w[2] * kPullY, dr_z = w[2] * kPullZ;
    const double px = width * x0 + left * dl_x + right * dr_x;
    double py = width * y0 + brow * db_y + left * dl_y + right * dr_y;
    double pz = width * z0 + brow * db_z + left * dl_z + right * dr_z;
    double dj_y = 0, dj_z = 0;
    if (w[3] != 0) {
      const double a = kJawAngle * jaw * w[3];
      const double c = std::cos(a), s = std::sin(a);
      const double vy = py - kPivotY, vz = pz - kPivotZ;
      py = kPivotY + vy * c - vz * s;
      pz = kPivotZ + vy * s + vz * c;
      const double da = kJawAngle * w[3];
      dj_y = -da * (vy * s + vz * c);
      dj_z = da * (vy * c - vz * s);
      auto turn = [c, s](double& y, double& z) {
        const double ty = y * c - z * s;
        z = y * s + z * c;
        y = ty;
      };
      turn(dw_y, dw_z);
      turn(db_y, db_z);
      turn(dl_y, dl_z);
      turn(dr_y, dr_z);
    }
    double* out = positions + 3 * i;
    double* J = jacobian + 3 * P * i;
#pragma GCC unroll 3
    for (int r = 0; r < 3; ++r) {
      const double r0 = R[3 * r], r1 = R[3 * r + 1], r2 = R[3 * r + 2];
      double* row = J + P * r;
      out[r] = r0 * px + r1 * py + r2 * pz + q[kT + r];
      row[kWidth] = r0 * x0 + r1 * dw_y + r2 * dw_z;
      row[kBrow] = r1 * db_y + r2 * db_z;
      row[kLeft] = r0 * dl_x + r1 * dl_y + r2 * dl_z;
      row[kRight] = r0 * dr_x + r1 * dr_y + r2 * dr_z;
      row[kJaw] = r1 * dj_y + r2 * dj_z;
#pragma GCC unroll 4
      for (int k = 0; k < 4; ++k)
        row[kRot + k] = dR[k][3 * r] * px + dR[k][3 * r + 1] * py + dR[k][3 * r + 2] * pz;
      row[kT] = r == 0;
      row[kT + 1] = r == 1;
      row[kT + 2] = r == 2;
    }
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
