// The hand model of tests/bench/hand_model.py evaluated by hand: the practical limit of a
// C++ programmer who knows the model. A frame is a rotation W (its axes, as columns) and
// an origin o, both in world coordinates. Once per call, from the wrist outwards: the
// joint angles, then each frame as its parent's W and o composed with its offset and its
// turn about its own axis, with the derivatives of W and o with respect to each joint
// angle of its chain and each quaternion component. Then one loop over the nodes: a node
// is o + W l for its frame and its constant local coordinates l, and its derivative with
// respect to a joint angle is dO + dW l; the three parameters of a sensor (raw, gain,
// offset) scale that one vector.
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "bench.h"
#include "hand_chain.h"
#include "pose.h"

namespace {
using namespace hand_chain;
constexpr int P = kNumParams;
constexpr int kMaxFrames = 64, kMaxJoints = 12;

struct FrameState {
  double W[9];  // row-major; column a is the frame's axis a
  double o[3];
  int num_joints;
  int sensor[kMaxJoints];
  double dW[kMaxJoints][9], dO[kMaxJoints][3];  // d/d(angle of each joint of the chain)
  double dWq[4][9], dOq[4][3];                  // d/d rot[k]
};
FrameState frames[kMaxFrames];

// B = A * Rot_axis(phi), and C = A * Rot_axis(phi) * K_axis (its derivative in phi),
// row-major 3x3.
void Turn(const double* A, int axis, double phi, double* B, double* C) {
  const double c = std::cos(phi), s = std::sin(phi);
  double R[9], K[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  if (axis == 0) {
    const double r[9] = {1, 0, 0, 0, c, -s, 0, s, c};
    std::memcpy(R, r, sizeof R);
    K[5] = -1, K[7] = 1;
  } else if (axis == 1) {
    const double r[9] = {c, 0, s, 0, 1, 0, -s, 0, c};
    std::memcpy(R, r, sizeof R);
    K[2] = 1, K[6] = -1;
  } else {
    const double r[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
    std::memcpy(R, r, sizeof R);
    K[1] = -1, K[3] = 1;
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      B[3 * i + j] = A[3 * i] * R[j] + A[3 * i + 1] * R[3 + j] + A[3 * i + 2] * R[6 + j];
  if (C == nullptr) return;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      C[3 * i + j] = B[3 * i] * K[j] + B[3 * i + 1] * K[3 + j] + B[3 * i + 2] * K[6 + j];
}

// y = x + M d (3-vector) .
inline void MulAdd(const double* M, const double* d, const double* x, double* y) {
  for (int r = 0; r < 3; ++r)
    y[r] = x[r] + M[3 * r] * d[0] + M[3 * r + 1] * d[1] + M[3 * r + 2] * d[2];
}

void Frames(const double* q) {
  FrameState& root = frames[0];
  double dR[4][9];
  pose::QuatRotationAndDerivatives(q + kRot, root.W, dR);
  for (int r = 0; r < 3; ++r) root.o[r] = q[kT + r];
  root.num_joints = 0;
  for (int k = 0; k < 4; ++k) {
    std::memcpy(root.dWq[k], dR[k], sizeof dR[k]);
    root.dOq[k][0] = root.dOq[k][1] = root.dOq[k][2] = 0.0;
  }
  for (int f = 1; f < kNumFrames; ++f) {
    const Frame& d = kFrames[f];
    const FrameState& p = frames[d.parent];
    FrameState& s = frames[f];
    MulAdd(p.W, d.offset, p.o, s.o);
    for (int k = 0; k < 4; ++k) MulAdd(p.dWq[k], d.offset, p.dOq[k], s.dOq[k]);
    for (int j = 0; j < p.num_joints; ++j) {
      MulAdd(p.dW[j], d.offset, p.dO[j], s.dO[j]);
      s.sensor[j] = p.sensor[j];
    }
    s.num_joints = p.num_joints;
    if (d.axis < 0) {
      std::memcpy(s.W, p.W, sizeof s.W);
      for (int k = 0; k < 4; ++k) std::memcpy(s.dWq[k], p.dWq[k], sizeof s.dWq[k]);
      for (int j = 0; j < p.num_joints; ++j) std::memcpy(s.dW[j], p.dW[j], sizeof s.dW[j]);
      continue;
    }
    const int k = d.sensor;
    const double theta = k >= 0 ? q[kGain + k] * (q[kRaw + k] - q[kOffset + k]) : d.angle;
    const double phi = d.sense * theta;
    if (k >= 0) {
      // d/dtheta of W Rot(sense theta) = sense W Rot K; the origin does not move.
      const int j = s.num_joints++;
      s.sensor[j] = k;
      Turn(p.W, d.axis, phi, s.W, s.dW[j]);
      for (double& x : s.dW[j]) x *= d.sense;
      s.dO[j][0] = s.dO[j][1] = s.dO[j][2] = 0.0;
    } else {
      Turn(p.W, d.axis, phi, s.W, nullptr);
    }
    for (int kk = 0; kk < 4; ++kk) Turn(p.dWq[kk], d.axis, phi, s.dWq[kk], nullptr);
    for (int j = 0; j < p.num_joints; ++j) Turn(p.dW[j], d.axis, phi, s.dW[j], nullptr);
  }
}

void Evaluate(const double* q, double* positions, double* jacobian) {
  Frames(q);
  for (int i = 0; i < kNumNodes; ++i) {
    const FrameState& F = frames[kNodeFrame[i]];
    const double* l = kNodeLocal + 3 * i;
    double* J = jacobian + 3 * P * i;
    std::memset(J, 0, 3 * P * sizeof(double));
    MulAdd(F.W, l, F.o, positions + 3 * i);
    for (int r = 0; r < 3; ++r) J[r * P + kT + r] = 1.0;
    for (int k = 0; k < 4; ++k) {
      double v[3];
      MulAdd(F.dWq[k], l, F.dOq[k], v);
      for (int r = 0; r < 3; ++r) J[r * P + kRot + k] = v[r];
    }
    for (int j = 0; j < F.num_joints; ++j) {
      const int s = F.sensor[j];
      const double g = q[kGain + s], a = q[kRaw + s] - q[kOffset + s];
      double v[3];
      MulAdd(F.dW[j], l, F.dO[j], v);
      for (int r = 0; r < 3; ++r) {
        double* row = J + r * P;
        row[kRaw + s] = g * v[r];
        row[kGain + s] = a * v[r];
        row[kOffset + s] = -g * v[r];
      }
    }
  }
}

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "hand";
  v.variant = "dense";
  v.init = [] {
    if (kNumFrames > kMaxFrames || bench::Model().num_params != P)
      throw std::runtime_error("hand_hand_bench.cc: the model is not the hand it was written for");
    for (int f = 0; f < kNumFrames; ++f) {
      int depth = 0;
      for (int g = f; g > 0; g = kFrames[g].parent) depth += kFrames[g].sensor >= 0;
      if (depth > kMaxJoints) throw std::runtime_error("hand_hand_bench.cc: chain too long");
    }
  };
  v.eval = Evaluate;
  return v;
}());
}  // namespace
