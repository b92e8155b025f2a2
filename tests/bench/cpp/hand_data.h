// Tables of the hand-written evaluations and the Ceres functors: the rest positions of
// the mesh and the region weights, read from the model's OBJ and CSV files by
// tests/bench/bench.py (hand_data.cc, written per model). The code that uses them is
// written by hand, the way a C++ programmer would write the model without dagc.
#ifndef DAG_BENCH_HAND_DATA_H_
#define DAG_BENCH_HAND_DATA_H_

namespace hand_data {
extern const int kNumNodes;
extern const int kNumWeights;   // weight columns per node (see hand_face.cc, hand_grid.cc)
extern const double kRest[];    // 3 * kNumNodes: x y z per node
extern const double kWeights[];  // kNumNodes * kNumWeights, 0 outside a region
}  // namespace hand_data

#endif  // DAG_BENCH_HAND_DATA_H_
