// Helpers shared by the runtime tests.
#ifndef DAG_TESTS_RUNTIME_TEST_UTIL_H_
#define DAG_TESTS_RUNTIME_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "dag/model.h"

namespace dag_test {

inline std::string DataPath(const std::string& name) {
  return std::string(DAG_TEST_DATA_DIR) + "/" + name;
}

// |a - b| <= tol * max(1, |a|, |b|): relative for large values, absolute near
// zero.
inline bool Near(double a, double b, double tol) {
  return std::fabs(a - b) <= tol * std::max({1.0, std::fabs(a), std::fabs(b)});
}

// Compares the model's analytic Jacobian at q with central differences.
inline void ExpectJacobianMatchesFiniteDifferences(const dag::Model& model,
                                                   const std::vector<double>& q,
                                                   double tol = 1e-6) {
  const int n = 3 * model.num_nodes();
  const int p = model.num_params();
  const dag::Evaluation at = model.EvaluateAt(q);
  for (int j = 0; j < p; ++j) {
    const double h = 1e-6 * std::max(1.0, std::fabs(q[j]));
    std::vector<double> plus = q;
    std::vector<double> minus = q;
    plus[j] += h;
    minus[j] -= h;
    const dag::Evaluation ep = model.EvaluateAt(plus, false);
    const dag::Evaluation em = model.EvaluateAt(minus, false);
    for (int r = 0; r < n; ++r) {
      const double numeric = (ep.positions[r] - em.positions[r]) / (2 * h);
      EXPECT_TRUE(Near(at.jacobian[r * p + j], numeric, tol))
          << model.name() << ": d(" << model.node_names()[r / 3] << "."
          << "xyz"[r % 3] << ")/d(" << model.param(j).name << ") analytic "
          << at.jacobian[r * p + j] << " numeric " << numeric;
    }
  }
}

}  // namespace dag_test

#endif  // DAG_TESTS_RUNTIME_TEST_UTIL_H_
