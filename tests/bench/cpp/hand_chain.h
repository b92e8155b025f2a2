// Tables of the hand model's hand-written evaluation and Ceres functor: the frame chain
// and the nodes of tests/bench/hand_model.py, written per model by tests/bench/bench.py
// (hand_chain_data.cc) from the chain file the model generator writes beside the .dag.
// The code that uses them is written by hand (hand_hand_bench.cc, ceres_hand_bench.cc).
//
// Frame f (parents come first; frame 0 is the wrist, posed by rot and t) is its parent's
// child at `offset` (in the parent's axes), turned about its own axis `axis` (0 x, 1 y,
// 2 z; -1: not turned) by sense * angle, where the angle is
// gain[sensor] * (raw[sensor] - offset[sensor]) for a sensor >= 0, else the constant
// `angle`. Node i is kNodeFrame[i].at(local): origin + axes * local.
#ifndef DAG_BENCH_HAND_CHAIN_H_
#define DAG_BENCH_HAND_CHAIN_H_

namespace hand_chain {

struct Frame {
  int parent;
  double offset[3];
  int axis;
  int sense;
  int sensor;
  double angle;
};

// The parameter vector of the model: raw[22], gain[22], offset[22], rot[4], t[3].
constexpr int kNumSensors = 22;
constexpr int kRaw = 0, kGain = 22, kOffset = 44, kRot = 66, kT = 70, kNumParams = 73;

extern const int kNumFrames;
extern const Frame kFrames[];
extern const int kNumNodes;
extern const int kNodeFrame[];
extern const double kNodeLocal[];  // 3 per node

}  // namespace hand_chain

#endif  // DAG_BENCH_HAND_CHAIN_H_
