// The benchmark's registry of evaluators: every adapter (dagc's generated code, the
// interpreted DAG, Ceres AutoDiff, SymForce, CasADi, the hand-written code, the store
// bound) registers one or more variants here at static initialisation; harness.cc
// checks each against dagc's dense Evaluate and times it.
#ifndef DAG_BENCH_BENCH_H_
#define DAG_BENCH_BENCH_H_

#include <functional>
#include <string>
#include <vector>

namespace bench {

// What the harness knows of the model (set by the dagc adapter, which every harness
// links, before any Init runs).
struct ModelInfo {
  int num_params = 0;
  int num_nodes = 0;
  std::string ir_path;  // IR JSON (for the interpreted DAG)
  std::vector<double> first_q;  // the first parameter vector (staged: its statics)
};
ModelInfo& Model();

struct Variant {
  std::string tool;
  std::string variant;
  // Jacobian layout of `eval`: dense (3N x P row-major), or CSR values in the pattern
  // row_start/cols (3N + 1 and nnz entries).
  bool sparse = false;
  const int* row_start = nullptr;
  const int* cols = nullptr;
  int nonzeros = 0;
  // Optional one-time set-up after the options are known (loading the IR, Prepare on
  // Model().first_q for the staged variant); its time is reported as init_s.
  std::function<void()> init;
  std::function<void(const double* q, double* positions, double* jacobian)> eval;
};

std::vector<Variant>& Registry();

struct Registrar {
  explicit Registrar(Variant v) { Registry().push_back(std::move(v)); }
};

}  // namespace bench

#endif  // DAG_BENCH_BENCH_H_
