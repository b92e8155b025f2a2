// The Ceres user's functor for the grid family of tests/bench/grid_model.py (see
// ceres_face.cc), differentiated by ceres::AutoDiffCostFunction (Jet<double, 12>).
#include <ceres/ceres.h>

#include <cmath>
#include <memory>

#include "bench.h"
#include "ceres_variant.h"
#include "hand_data.h"
#include "pose.h"

namespace {
constexpr int P = 12;
enum { kWidth, kBrow, kLeft, kRight, kJaw, kRot, kT = 9 };

struct GridFunctor {
  template <typename T>
  bool operator()(const T* const q, T* out) const {
    using std::cos;
    using std::sin;
    T R[9];
    pose::QuatRotation(q + kRot, R);
    const double* rest = hand_data::kRest;
    for (int i = 0; i < hand_data::kNumNodes; ++i) {
      const double* w = hand_data::kWeights + 4 * i;
      T x = q[kWidth] * rest[3 * i], y = q[kWidth] * rest[3 * i + 1],
        z = q[kWidth] * rest[3 * i + 2];
      if (w[0] != 0) {
        const T d = q[kBrow] * w[0];
        y += d * 8.0;
        z += d * 1.0;
      }
      if (w[1] != 0) {
        const T d = q[kLeft] * w[1];
        x += d * 6.0;
        y += d * 4.0;
        z += d * -2.0;
      }
      if (w[2] != 0) {
        const T d = q[kRight] * w[2];
        x += d * -6.0;
        y += d * 4.0;
        z += d * -2.0;
      }
      if (w[3] != 0) {
        const T a = 0.3 * q[kJaw] * w[3];
        const T c = cos(a), s = sin(a);
        const T vy = y + 20.0, vz = z + 60.0;
        y = -20.0 + vy * c - vz * s;
        z = -60.0 + vy * s + vz * c;
      }
      for (int r = 0; r < 3; ++r)
        out[3 * i + r] = R[3 * r] * x + R[3 * r + 1] * y + R[3 * r + 2] * z + q[kT + r];
    }
    return true;
  }
};

bench::Registrar dense(bench::CeresAutoDiffVariant<P>("ceres_grid.cc", [] {
  return bench::CeresFunctor<GridFunctor>{std::make_unique<GridFunctor>(), hand_data::kNumNodes};
}));
}  // namespace
