// What a Ceres user writes by hand for the hand model: a templated functor computing the
// 3N positions from q (the frame chain from the posed wrist outwards, then every node as
// its frame's origin + axes * local coordinates), differentiated by
// ceres::AutoDiffCostFunction (dual numbers, Jet<double, 73>).
#include <ceres/ceres.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "bench.h"
#include "hand_chain.h"
#include "pose.h"

namespace {
using namespace hand_chain;

struct HandFunctor {
  template <typename T>
  bool operator()(const T* const q, T* out) const {
    using std::cos;
    using std::sin;
    // W: row-major axes (columns), o: origin; per frame.
    std::vector<T> W(9 * kNumFrames), o(3 * kNumFrames);
    pose::QuatRotation(q + kRot, W.data());
    for (int r = 0; r < 3; ++r) o[r] = q[kT + r];
    for (int f = 1; f < kNumFrames; ++f) {
      const Frame& d = kFrames[f];
      const T* pw = &W[9 * d.parent];
      const T* po = &o[3 * d.parent];
      T* w = &W[9 * f];
      for (int r = 0; r < 3; ++r)
        o[3 * f + r] = po[r] + pw[3 * r] * d.offset[0] + pw[3 * r + 1] * d.offset[1] +
                       pw[3 * r + 2] * d.offset[2];
      if (d.axis < 0) {
        for (int e = 0; e < 9; ++e) w[e] = pw[e];
        continue;
      }
      const T phi = d.sensor >= 0
          ? T(double(d.sense)) * q[kGain + d.sensor] * (q[kRaw + d.sensor] - q[kOffset + d.sensor])
          : T(d.sense * d.angle);
      const T c = cos(phi), s = sin(phi);
      // columns b, e of the turn about axis a: the plane the turn moves
      const int a = d.axis, b = (a + 1) % 3, e = (a + 2) % 3;
      for (int r = 0; r < 3; ++r) {
        w[3 * r + a] = pw[3 * r + a];
        w[3 * r + b] = pw[3 * r + b] * c + pw[3 * r + e] * s;
        w[3 * r + e] = pw[3 * r + e] * c - pw[3 * r + b] * s;
      }
    }
    for (int i = 0; i < kNumNodes; ++i) {
      const T* w = &W[9 * kNodeFrame[i]];
      const T* org = &o[3 * kNodeFrame[i]];
      const double* l = kNodeLocal + 3 * i;
      for (int r = 0; r < 3; ++r)
        out[3 * i + r] = org[r] + w[3 * r] * l[0] + w[3 * r + 1] * l[1] + w[3 * r + 2] * l[2];
    }
    return true;
  }
};

std::unique_ptr<ceres::CostFunction> cost;

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "ceres_autodiff";
  v.variant = "dense";
  v.init = [] {
    if (bench::Model().num_params != kNumParams)
      throw std::runtime_error("ceres_hand_bench.cc: the model is not the hand it was written for");
    cost = std::make_unique<
        ceres::AutoDiffCostFunction<HandFunctor, ceres::DYNAMIC, kNumParams>>(
        new HandFunctor, 3 * kNumNodes);
  };
  v.eval = [](const double* q, double* p, double* j) {
    const double* params[1] = {q};
    double* jacobians[1] = {j};
    cost->Evaluate(params, p, jacobians);
  };
  return v;
}());
}  // namespace
