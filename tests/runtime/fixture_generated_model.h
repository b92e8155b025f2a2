// TEST FIXTURE, not a model: a hand-written struct of the shape `dagc compile`
// generates (design/interfaces.md plus kinds, bounds and levels of detail), so
// the runtime's adapter and registry can be tested without the code generator.
//
// Three nodes: base = (0, 0, 0); tip = base + len * (cos a, sin a, 0);
// lifted = tip + bend * (0, 0, 1). q = (len: static, a: global, bend: local).
#ifndef DAG_TESTS_RUNTIME_FIXTURE_GENERATED_MODEL_H_
#define DAG_TESTS_RUNTIME_FIXTURE_GENERATED_MODEL_H_

#include <cmath>

namespace dag_test_fixtures {

struct FixtureArm {
  static constexpr int kNumParams = 3;
  static constexpr int kNumNodes = 3;
  static constexpr int kNumTriangles = 1;
  static constexpr const char* kParamNames[] = {"len", "a", "bend"};
  static constexpr const char* kParamKinds[] = {"static", "global", "local"};
  static constexpr double kParamLower[] = {0.1, -HUGE_VAL, 0.0};
  static constexpr double kParamUpper[] = {10.0, HUGE_VAL, 1.0};
  static constexpr const char* kNodeNames[] = {"base", "tip", "lifted"};
  static constexpr double kDefaultParams[] = {1.0, 0.0, 0.0};
  static constexpr int kTriangles[][3] = {{0, 1, 2}};
  static constexpr int kNumLandmarks = 1;
  static constexpr const char* kLandmarkNames[] = {"end"};
  static constexpr int kLandmarkNodes[] = {2};
  static constexpr int kNumLods = 1;
  static constexpr const char* kLodNames[] = {"ends"};
  static constexpr int kLodSizes[] = {2};
  static constexpr int kLod0Nodes[] = {0, 2};
  static constexpr const int* kLodNodes[] = {kLod0Nodes};

  static void Evaluate(const double* q, double* positions, double* jacobian) {
    const double c = std::cos(q[1]);
    const double s = std::sin(q[1]);
    const double p[9] = {0, 0,        0,        q[0] * c, q[0] * s,
                         0, q[0] * c, q[0] * s, q[2]};
    for (int i = 0; i < 9; ++i) positions[i] = p[i];
    if (jacobian == nullptr) return;
    for (int i = 0; i < 27; ++i) jacobian[i] = 0.0;
    for (int node = 1; node < 3; ++node) {
      double* row = jacobian + 9 * node;
      row[0] = c;          // dx/dlen
      row[1] = -q[0] * s;  // dx/da
      row[3] = s;          // dy/dlen
      row[4] = q[0] * c;   // dy/da
    }
    jacobian[8 * 3 + 2] = 1.0;  // dz(lifted)/dbend
  }

  static inline int lod_evaluations =
      0;  // to see that adapters use EvaluateLod
  static void EvaluateLod(int lod, const double* q, double* positions,
                          double* jacobian) {
    ++lod_evaluations;
    (void)lod;  // the only lod: nodes 0 and 2
    double all_p[9];
    double all_j[27];
    Evaluate(q, all_p, jacobian ? all_j : nullptr);
    for (int k = 0; k < 2; ++k) {
      const int node = kLod0Nodes[k];
      for (int a = 0; a < 3; ++a) {
        positions[3 * k + a] = all_p[3 * node + a];
        if (jacobian == nullptr) continue;
        for (int j = 0; j < 3; ++j)
          jacobian[(3 * k + a) * 3 + j] = all_j[(3 * node + a) * 3 + j];
      }
    }
  }

  // Rows: base x y z (empty), tip x y (len, a), tip z (empty), lifted x y (len,
  // a), lifted z (bend).
  static constexpr int kJacobianNonZeros = 9;
  static constexpr int kJacobianRowStart[] = {0, 0, 0, 0, 2, 4, 4, 6, 8, 9};
  static constexpr int kJacobianCols[] = {0, 1, 0, 1, 0, 1, 0, 1, 2};

  static void EvaluateSparse(const double* q, double* positions,
                             double* values) {
    double jacobian[27];
    Evaluate(q, positions, jacobian);
    int v = 0;
    for (int row = 0; row < 9; ++row) {
      for (int k = kJacobianRowStart[row]; k < kJacobianRowStart[row + 1];
           ++k) {
        values[v++] = jacobian[row * 3 + kJacobianCols[k]];
      }
    }
  }
};

// FixtureArm with the staged evaluation of a generated model: Prepare keeps the
// static len, EvaluatePrepared evaluates with it. Counts its calls, to see that
// dag::GeneratedModel and the Ceres cache use them.
struct FixtureStagedArm : FixtureArm {
  struct Prepared {
    double len = 0.0;
  };
  static inline int prepare_calls = 0;
  static inline int evaluate_prepared_calls = 0;
  static void Prepare(const double* q, Prepared* prepared) {
    ++prepare_calls;
    prepared->len = q[0];
  }
  static void EvaluatePrepared(const Prepared& prepared, const double* q,
                               double* positions, double* jacobian) {
    ++evaluate_prepared_calls;
    const double merged[3] = {prepared.len, q[1], q[2]};
    Evaluate(merged, positions, jacobian);
  }
};

// The minimal shape: no kinds, bounds, lods, triangles or landmarks (zero-count
// arrays omitted), to check that the adapter copes with what a generator may
// leave out. One node: p = (x, 0, 0).
struct FixturePoint {
  static constexpr int kNumParams = 1;
  static constexpr int kNumNodes = 1;
  static constexpr int kNumTriangles = 0;
  static constexpr const char* kParamNames[] = {"x"};
  static constexpr const char* kNodeNames[] = {"p"};
  static constexpr double kDefaultParams[] = {0.5};
  static constexpr int kNumLandmarks = 0;
  static constexpr int kJacobianNonZeros = 1;
  static constexpr int kJacobianRowStart[] = {0, 1, 1, 1};
  static constexpr int kJacobianCols[] = {0};
  static void Evaluate(const double* q, double* positions, double* jacobian) {
    positions[0] = q[0];
    positions[1] = positions[2] = 0.0;
    if (jacobian != nullptr) {
      jacobian[0] = 1.0;
      jacobian[1] = jacobian[2] = 0.0;
    }
  }
  static void EvaluateSparse(const double* q, double* positions,
                             double* values) {
    Evaluate(q, positions, nullptr);
    values[0] = 1.0;
  }
};

}  // namespace dag_test_fixtures

#endif  // DAG_TESTS_RUNTIME_FIXTURE_GENERATED_MODEL_H_
