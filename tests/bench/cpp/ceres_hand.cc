// What a Ceres user writes by hand for models/hand: a templated functor computing the 3N
// positions from q (the frames of hand_frames.h from the posed forearm outwards, each
// its parent's rotation and origin composed with its offset, its constant turn and its
// joint's turn; then every node as the weighted sum of origin + axes * local over its
// frames), differentiated by ceres::AutoDiffCostFunction (dual numbers, Jet<double, 82>).
#include <ceres/ceres.h>

#include <cmath>
#include <memory>
#include <vector>

#include "bench.h"
#include "ceres_variant.h"
#include "hand_frames.h"
#include "pose.h"

namespace {
using namespace hand_frames;

struct HandFunctor {
  explicit HandFunctor(Hand h) : hand(std::move(h)) {}

  template <typename T>
  bool operator()(const T* const q, T* out) const {
    using std::cos;
    using std::sin;
    const size_t F = hand.frames.size();
    std::vector<T> R(9 * F), o(3 * F), A(9);
    pose::QuatRotation(q + kRot, R.data());
    for (int r = 0; r < 3; ++r) o[r] = q[kT + r];
    for (size_t f = 1; f < F; ++f) {
      const Frame& d = hand.frames[f];
      const T* pr = &R[9 * d.parent];
      const T* po = &o[3 * d.parent];
      T* w = &R[9 * f];
      for (int r = 0; r < 3; ++r)
        o[3 * f + r] = po[r] + pr[3 * r] * d.offset[0] + pr[3 * r + 1] * d.offset[1] +
                       pr[3 * r + 2] * d.offset[2];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          A[3 * i + j] = d.has_M ? pr[3 * i] * d.M[j] + pr[3 * i + 1] * d.M[3 + j] +
                                       pr[3 * i + 2] * d.M[6 + j]
                                 : pr[3 * i + j];
      if (d.axis < 0) {
        for (int e = 0; e < 9; ++e) w[e] = A[e];
        continue;
      }
      T phi(0.0);
      for (const Term& t : d.angle) {
        const T angle = q[kGain + t.sensor] * (q[kRaw + t.sensor] - q[kOffset + t.sensor]);
        phi += t.param >= 0 ? T(t.coef) * q[t.param] * angle : T(t.coef) * angle;
      }
      const T c = cos(phi), s = sin(phi);
      // columns b, e of the turn about axis a: the plane the turn moves
      const int a = d.axis, b = (a + 1) % 3, e = (a + 2) % 3;
      for (int r = 0; r < 3; ++r) {
        w[3 * r + a] = A[3 * r + a];
        w[3 * r + b] = A[3 * r + b] * c + A[3 * r + e] * s;
        w[3 * r + e] = A[3 * r + e] * c - A[3 * r + b] * s;
      }
    }
    for (size_t i = 0; i < hand.nodes.size(); ++i) {
      for (int r = 0; r < 3; ++r) out[3 * i + r] = T(0.0);
      for (const NodeTerm& t : hand.nodes[i]) {
        const T* w = &R[9 * t.frame];
        const T* org = &o[3 * t.frame];
        const double* l = t.local;
        for (int r = 0; r < 3; ++r)
          out[3 * i + r] += t.weight * (org[r] + w[3 * r] * l[0] + w[3 * r + 1] * l[1] +
                                        w[3 * r + 2] * l[2]);
      }
    }
    return true;
  }

  Hand hand;
};

bench::Registrar dense(bench::CeresAutoDiffVariant<kNumParams>("ceres_hand.cc", [] {
  Hand h = Load(ModelDir());
  const int n = static_cast<int>(h.nodes.size());
  return bench::CeresFunctor<HandFunctor>{std::make_unique<HandFunctor>(std::move(h)), n};
}));
}  // namespace
