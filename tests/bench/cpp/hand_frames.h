// The frame chain of models/hand, written by hand from models/hand/hand.dag (what its
// frames and nodes are) with the geometry read at start-up from the model's own CSV
// files (hand_digits.csv, hand_palm.csv, hand_joints.csv, hand_forearm.csv), for the
// hand-written evaluation (hand_hand.cc) and the Ceres functor (ceres_hand.cc). Nothing
// here comes from dagc: the benchmark checks both against dagc's Evaluate.
//
// A frame is a rotation R (its axes as columns, orthonormal) and an origin o, in
// millimetres (hand.dag's frames have axis points `unit` = 100 mm from the origin and
// its at()/child() divide by it, so a point p of a frame is o + R p).
#ifndef DAG_BENCH_HAND_FRAMES_H_
#define DAG_BENCH_HAND_FRAMES_H_

#include <string>
#include <vector>

namespace hand_frames {

// models/hand's parameter vector, in declaration order: raw[22], rot[4], t[3],
// gain[22], offset[22], cross[8], dip_coupling.
constexpr int kNumSensors = 22;
constexpr int kRaw = 0, kRot = 22, kT = 26, kGain = 29, kOffset = 51, kCross = 73,
              kDipCoupling = 81, kNumParams = 82;

// One term of a joint's angle: coef * angle(sensor), times q[param] when param >= 0 (a
// cross-coupling term or dip_coupling), where angle(k) = gain[k] * (raw[k] - offset[k]).
struct Term {
  int sensor;
  double coef;
  int param;
};

// Frame f > 0: the child of frame `parent` at `offset` (mm, in the parent's axes), with
// the parent's axes times the constant matrix M (row-major: the identity except at a
// digit's base, where it turns the palm's axes into the digit's), then turned about its
// own axis `axis` (0 x, 1 y, 2 z; -1: not turned) by the sum of its angle's terms,
// right-handed, about its own origin. Frame 0 is the forearm: R = rotation(rot), o = t.
struct Frame {
  std::string name;
  int parent;
  double offset[3];
  double M[9];
  bool has_M;
  int axis;
  std::vector<Term> angle;
};

// Node i is the sum over its terms of weight * (o_f + R_f local): one term, or two for
// a ring over a joint (the mean of the two frames that meet there).
struct NodeTerm {
  int frame;
  double weight;
  double local[3];
};

struct Hand {
  std::vector<Frame> frames;               // parents first
  std::vector<std::vector<NodeTerm>> nodes;  // in the model's output order
};

// Builds the hand from the CSV files in `dir` (models/hand); throws std::runtime_error
// naming the file and what is wrong when one is missing or malformed.
Hand Load(const std::string& dir);

// The model's directory, compiled in by tests/bench/bench.py (-DHAND_MODEL_DIR=...).
const char* ModelDir();

}  // namespace hand_frames

#endif  // DAG_BENCH_HAND_FRAMES_H_
