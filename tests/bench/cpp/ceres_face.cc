// What a Ceres user writes by hand for the face model: a templated functor computing
// the 3N positions from q (face.dag's layers in order), differentiated by
// ceres::AutoDiffCostFunction (dual numbers, Jet<double, 16>).
#include <ceres/ceres.h>

#include <cmath>
#include <memory>

#include "bench.h"
#include "ceres_variant.h"
#include "hand_data.h"
#include "pose.h"

namespace {
constexpr int P = 16;
enum { kBrow, kSmileL, kSmileR, kJaw, kRot, kT = 8, kFw = 11, kFh, kJw, kEs, kNl };

struct FaceFunctor {
  template <typename T>
  bool operator()(const T* const q, T* out) const {
    using std::cos;
    using std::sin;
    T R[9];
    pose::QuatRotation(q + kRot, R);
    const double* rest = hand_data::kRest;
    for (int i = 0; i < hand_data::kNumNodes; ++i) {
      const double* w = hand_data::kWeights + 9 * i;
      T x(rest[3 * i]), y(rest[3 * i + 1]), z(rest[3 * i + 2]);
      if (w[0] != 0) x = x * (T(1.0) + (q[kFw] - T(1.0)) * w[0]);
      if (w[1] != 0) y = y * (T(1.0) + (q[kFh] - T(1.0)) * w[1]);
      if (w[2] != 0) x = x * (T(1.0) + (q[kJw] - T(1.0)) * w[2]);
      if (w[3] != 0) x = x * (T(1.0) + q[kEs] * w[3] / 60.5);
      if (w[4] != 0) {
        const T d = q[kNl] * w[4];
        y += d * -0.866;
        z += d * 0.5;
      }
      if (w[5] != 0) {
        const T d = q[kBrow] * w[5];
        y += d * 8.0;
        z += d * 1.5;
      }
      if (w[6] != 0) {
        const T d = q[kSmileL] * w[6];
        x += d * 6.0;
        y += d * 4.0;
        z += d * -2.0;
      }
      if (w[7] != 0) {
        const T d = q[kSmileR] * w[7];
        x += d * -6.0;
        y += d * 4.0;
        z += d * -2.0;
      }
      if (w[8] != 0) {
        const T a = 0.3 * q[kJaw] * w[8];
        const T c = cos(a), s = sin(a);
        const T vy = y + 30.0, vz = z + 88.0;
        y = -30.0 + vy * c - vz * s;
        z = -88.0 + vy * s + vz * c;
      }
      for (int r = 0; r < 3; ++r)
        out[3 * i + r] = R[3 * r] * x + R[3 * r + 1] * y + R[3 * r + 2] * z + q[kT + r];
    }
    return true;
  }
};

bench::Registrar dense(bench::CeresAutoDiffVariant<P>("ceres_face.cc", [] {
  return bench::CeresFunctor<FaceFunctor>{std::make_unique<FaceFunctor>(), hand_data::kNumNodes};
}));
}  // namespace
