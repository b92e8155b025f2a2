// models/hand evaluated by hand: the practical limit of a C++ programmer who knows the
// model (its frames and nodes in hand_frames.h, the geometry from its CSV files).
//
// Once per call, from the forearm outwards: the 22 sensor angles gain * (raw - offset),
// then each frame as its parent's rotation R and origin o composed with its offset, its
// constant turn M and its turn about its own axis by its joint angle, with the
// derivatives of R and o with respect to each joint angle of its chain and to each
// quaternion component. Then one loop over the nodes: a node is the weighted sum of
// o + R l over its one or two frames; its derivative with respect to a joint angle,
// dO + dR l, goes to the joint's sensors' raw, gain and offset by the chain rule
// (d angle/d raw = gain, d/d gain = raw - offset, d/d offset = -gain), times each
// term's coefficient, and to the coupling parameter of a cross or DIP term (d/d cross =
// the coupled angle).
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "bench.h"
#include "hand_frames.h"
#include "pose.h"

namespace {
using namespace hand_frames;
constexpr int P = kNumParams;
constexpr int kMaxJoints = 12, kMaxNodeTerms = 2;

struct FrameData {
  int parent;
  double offset[3];
  double M[9];
  bool has_M;
  int axis;
  int first_term, num_terms;  // into terms
};

struct FrameState {
  double R[9];  // row-major; column a is the frame's axis a
  double o[3];
  int num_joints;              // the joints of the chain from the forearm
  int joint[kMaxJoints];       // frame index of each
  double dR[kMaxJoints][9], dO[kMaxJoints][3];  // d/d(angle of each joint)
  double dRq[4][9], dOq[4][3];                  // d/d rot[k]
};

struct NodeData {
  int num_terms;
  int frame[kMaxNodeTerms];
  double weight[kMaxNodeTerms];
  double local[kMaxNodeTerms][3];
  int deepest;  // the term whose chain holds the others' (a prefix of it)
};

std::vector<FrameData> frames;
std::vector<Term> terms;
// Per term, set once per call: d(joint angle)/d(angle(sensor)) and d/d(its coupling
// parameter), the chain rule's factors shared by every node.
std::vector<double> term_scale, term_coupling;
std::vector<NodeData> nodes;
std::vector<FrameState> state;

// y = x + M d (3-vector).
inline void MulAdd(const double* M, const double* d, const double* x, double* y) {
  for (int r = 0; r < 3; ++r)
    y[r] = x[r] + M[3 * r] * d[0] + M[3 * r + 1] * d[1] + M[3 * r + 2] * d[2];
}

// B = A M, row-major 3x3.
inline void MatMul(const double* A, const double* M, double* B) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      B[3 * i + j] = A[3 * i] * M[j] + A[3 * i + 1] * M[3 + j] + A[3 * i + 2] * M[6 + j];
}

// B = A Rot_axis(phi): of A's columns, the two across the axis turn (b = axis + 1,
// e = axis + 2 mod 3): B_b = c A_b + s A_e, B_e = c A_e - s A_b. In place is fine.
inline void Turn(const double* A, int axis, double c, double s, double* B) {
  const int a = axis, b = (axis + 1) % 3, e = (axis + 2) % 3;
  for (int r = 0; r < 3; ++r) {
    const double ab = A[3 * r + b], ae = A[3 * r + e];
    B[3 * r + a] = A[3 * r + a];
    B[3 * r + b] = c * ab + s * ae;
    B[3 * r + e] = c * ae - s * ab;
  }
}

// d(A Rot_axis(phi))/dphi from B = A Rot_axis(phi): column a 0, b = B_e, e = -B_b.
inline void TurnDerivative(const double* B, int axis, double* D) {
  const int a = axis, b = (axis + 1) % 3, e = (axis + 2) % 3;
  for (int r = 0; r < 3; ++r) {
    D[3 * r + a] = 0.0;
    D[3 * r + b] = B[3 * r + e];
    D[3 * r + e] = -B[3 * r + b];
  }
}

void Frames(const double* q, const double* theta) {
  FrameState& root = state[0];
  double dR[4][9];
  pose::QuatRotationAndDerivatives(q + kRot, root.R, dR);
  for (int r = 0; r < 3; ++r) root.o[r] = q[kT + r];
  root.num_joints = 0;
  for (int k = 0; k < 4; ++k) {
    std::memcpy(root.dRq[k], dR[k], sizeof dR[k]);
    root.dOq[k][0] = root.dOq[k][1] = root.dOq[k][2] = 0.0;
  }
  for (size_t f = 1; f < frames.size(); ++f) {
    const FrameData& d = frames[f];
    const FrameState& p = state[d.parent];
    FrameState& s = state[f];
    const int n = p.num_joints;
    // the origin: the parent's point at the offset
    MulAdd(p.R, d.offset, p.o, s.o);
    for (int k = 0; k < 4; ++k) MulAdd(p.dRq[k], d.offset, p.dOq[k], s.dOq[k]);
    for (int j = 0; j < n; ++j) {
      MulAdd(p.dR[j], d.offset, p.dO[j], s.dO[j]);
      s.joint[j] = p.joint[j];
    }
    s.num_joints = n;
    // the axes: the parent's, times M, turned
    if (d.has_M) {
      MatMul(p.R, d.M, s.R);
      for (int k = 0; k < 4; ++k) MatMul(p.dRq[k], d.M, s.dRq[k]);
      for (int j = 0; j < n; ++j) MatMul(p.dR[j], d.M, s.dR[j]);
    } else {
      std::memcpy(s.R, p.R, sizeof s.R);
      for (int k = 0; k < 4; ++k) std::memcpy(s.dRq[k], p.dRq[k], sizeof s.dRq[k]);
      for (int j = 0; j < n; ++j) std::memcpy(s.dR[j], p.dR[j], sizeof s.dR[j]);
    }
    if (d.axis < 0) continue;
    double phi = 0.0;
    for (int t = d.first_term; t < d.first_term + d.num_terms; ++t) {
      const Term& term = terms[t];
      phi += term.coef * (term.param >= 0 ? q[term.param] : 1.0) * theta[term.sensor];
    }
    const double c = std::cos(phi), sn = std::sin(phi);
    Turn(s.R, d.axis, c, sn, s.R);
    for (int k = 0; k < 4; ++k) Turn(s.dRq[k], d.axis, c, sn, s.dRq[k]);
    for (int j = 0; j < n; ++j) Turn(s.dR[j], d.axis, c, sn, s.dR[j]);
    // the frame's own joint: its axes turn, its origin stays
    s.joint[n] = static_cast<int>(f);
    TurnDerivative(s.R, d.axis, s.dR[n]);
    s.dO[n][0] = s.dO[n][1] = s.dO[n][2] = 0.0;
    s.num_joints = n + 1;
  }
}

void Evaluate(const double* q, double* positions, double* jacobian) {
  double theta[kNumSensors], gain[kNumSensors], diff[kNumSensors];
  for (int k = 0; k < kNumSensors; ++k) {
    gain[k] = q[kGain + k];
    diff[k] = q[kRaw + k] - q[kOffset + k];
    theta[k] = gain[k] * diff[k];
  }
  Frames(q, theta);
  // A term c * angle(k) of a joint's angle (c = coef, or coef * q[param] when coupled):
  // d(angle)/d(angle(k)) = c, and d(angle)/d(param) = coef * angle(k).
  for (size_t t = 0; t < terms.size(); ++t) {
    const Term& term = terms[t];
    term_scale[t] = term.coef * (term.param >= 0 ? q[term.param] : 1.0);
    term_coupling[t] = term.coef * theta[term.sensor];
  }
  constexpr int kCoupled = kNumParams - kCross;  // cross[8], dip_coupling
  for (size_t i = 0; i < nodes.size(); ++i) {
    const NodeData& nd = nodes[i];
    double x[3] = {0, 0, 0}, wsum = 0.0;
    double rot[3][4] = {};
    for (int t = 0; t < nd.num_terms; ++t) {
      const FrameState& F = state[nd.frame[t]];
      const double w = nd.weight[t];
      double v[3];
      MulAdd(F.R, nd.local[t], F.o, v);
      for (int r = 0; r < 3; ++r) x[r] += w * v[r];
      wsum += w;
      for (int k = 0; k < 4; ++k) {
        MulAdd(F.dRq[k], nd.local[t], F.dOq[k], v);
        for (int r = 0; r < 3; ++r) rot[r][k] += w * v[r];
      }
    }
    // d position / d angle(k) per sensor, and d / d coupling parameter, summed over the
    // joints of the node's chain
    double U[3][kNumSensors] = {}, C[3][kCoupled] = {};
    const FrameState& deep = state[nd.frame[nd.deepest]];
    for (int j = 0; j < deep.num_joints; ++j) {
      double u[3] = {0, 0, 0};
      for (int t = 0; t < nd.num_terms; ++t) {
        const FrameState& F = state[nd.frame[t]];
        if (j >= F.num_joints) continue;
        double v[3];
        MulAdd(F.dR[j], nd.local[t], F.dO[j], v);
        for (int r = 0; r < 3; ++r) u[r] += nd.weight[t] * v[r];
      }
      const FrameData& fd = frames[deep.joint[j]];
      for (int t = fd.first_term; t < fd.first_term + fd.num_terms; ++t) {
        const int s = terms[t].sensor;
        for (int r = 0; r < 3; ++r) U[r][s] += term_scale[t] * u[r];
        if (terms[t].param >= 0)
          for (int r = 0; r < 3; ++r) C[r][terms[t].param - kCross] += term_coupling[t] * u[r];
      }
    }
    // the three rows, every entry written once, in parameter order
    for (int r = 0; r < 3; ++r) {
      double* row = jacobian + (3 * i + r) * P;
      positions[3 * i + r] = x[r];
      for (int k = 0; k < kNumSensors; ++k) row[kRaw + k] = gain[k] * U[r][k];
      for (int k = 0; k < 4; ++k) row[kRot + k] = rot[r][k];
      for (int c = 0; c < 3; ++c) row[kT + c] = c == r ? wsum : 0.0;
      for (int k = 0; k < kNumSensors; ++k) row[kGain + k] = diff[k] * U[r][k];
      for (int k = 0; k < kNumSensors; ++k) row[kOffset + k] = -gain[k] * U[r][k];
      for (int c = 0; c < kCoupled; ++c) row[kCross + c] = C[r][c];
    }
  }
}

void Init() {
  if (bench::Model().num_params != P) throw std::runtime_error("hand_hand.cc: not models/hand");
  const Hand h = Load(ModelDir());
  if (static_cast<int>(h.nodes.size()) != bench::Model().num_nodes)
    throw std::runtime_error("hand_hand.cc: models/hand has " +
                             std::to_string(bench::Model().num_nodes) + " nodes, its CSVs give " +
                             std::to_string(h.nodes.size()));
  frames.clear();
  terms.clear();
  nodes.clear();
  std::vector<int> depth(h.frames.size(), 0);
  for (size_t f = 0; f < h.frames.size(); ++f) {
    const Frame& fr = h.frames[f];
    FrameData d{fr.parent, {}, {}, fr.has_M, fr.axis, static_cast<int>(terms.size()),
                static_cast<int>(fr.angle.size())};
    std::memcpy(d.offset, fr.offset, sizeof d.offset);
    std::memcpy(d.M, fr.M, sizeof d.M);
    terms.insert(terms.end(), fr.angle.begin(), fr.angle.end());
    frames.push_back(d);
    if (f > 0) depth[f] = depth[fr.parent] + (fr.axis >= 0);
    if (depth[f] > kMaxJoints) throw std::runtime_error("hand_hand.cc: chain too long");
  }
  // a frame's ancestors, to check that a node's frames lie on one chain
  auto ancestor = [&](int a, int f) {
    for (; f >= 0; f = h.frames[f].parent)
      if (f == a) return true;
    return false;
  };
  for (const auto& n : h.nodes) {
    if (n.empty() || n.size() > kMaxNodeTerms) throw std::runtime_error("hand_hand.cc: node terms");
    NodeData d{};
    d.num_terms = static_cast<int>(n.size());
    for (int t = 0; t < d.num_terms; ++t) {
      d.frame[t] = n[t].frame;
      d.weight[t] = n[t].weight;
      std::memcpy(d.local[t], n[t].local, sizeof d.local[t]);
      if (depth[n[t].frame] > depth[d.frame[d.deepest]]) d.deepest = t;
    }
    for (int t = 0; t < d.num_terms; ++t)
      if (!ancestor(d.frame[t], d.frame[d.deepest]))
        throw std::runtime_error("hand_hand.cc: a node's frames are not on one chain");
    nodes.push_back(d);
  }
  state.assign(frames.size(), FrameState{});
  term_scale.assign(terms.size(), 0.0);
  term_coupling.assign(terms.size(), 0.0);
  for (const Term& t : terms)
    if (t.param >= 0 && (t.param < kCross || t.param >= kNumParams))
      throw std::runtime_error("hand_hand.cc: a coupling parameter outside cross, dip_coupling");
}

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "hand";
  v.variant = "dense";
  v.init = Init;
  v.eval = Evaluate;
  return v;
}());
}  // namespace
