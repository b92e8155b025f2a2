// Helpers shared by the runtime tests.
#ifndef DAG_TESTS_RUNTIME_TEST_UTIL_H_
#define DAG_TESTS_RUNTIME_TEST_UTIL_H_

#include <gtest/gtest.h>
#include "test_paths.h"  // DAG_*: paths of the tests' files

#include <algorithm>
#include <cmath>
#include <memory>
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

// The staged evaluation against the unstaged one: Prepare at `shape` (its
// global and local entries replaced by NaN: Prepare must not read them), then
// EvaluatePrepared, EvaluatePreparedNodes (every other node, backwards) and
// EvaluatePreparedLod (every lod) at `q` (its static entries replaced by NaN:
// they must not be read) give what Evaluate, EvaluateNodes and EvaluateLod give
// at q with shape's static values, with and without the Jacobian, to `tol`
// (Near; 0: the same values).
inline void ExpectStagedMatchesEvaluate(const dag::Model& model,
                                        const std::vector<double>& shape,
                                        const std::vector<double>& q,
                                        double tol) {
  const double nan = std::nan("");
  const int p = model.num_params();
  std::vector<double> shape_only = shape;
  std::vector<double> dynamic_only = q;
  std::vector<double> merged = q;
  for (int j = 0; j < p; ++j) {
    if (model.param(j).kind == dag::ParamKind::kStatic) {
      dynamic_only[j] = nan;
      merged[j] = shape[j];
    } else {
      shape_only[j] = nan;
    }
  }
  std::unique_ptr<dag::PreparedState> state = model.NewPreparedState();
  EXPECT_FALSE(state->prepared());
  model.Prepare(shape_only.data(), state.get());
  EXPECT_TRUE(state->prepared());
  EXPECT_EQ(&state->model(), &model);

  auto expect_same = [&](const std::vector<double>& want,
                         const std::vector<double>& got, const char* what) {
    ASSERT_EQ(want.size(), got.size());
    int differing = 0;
    for (size_t i = 0; i < want.size(); ++i) {
      if (!Near(want[i], got[i], tol) && ++differing <= 5) {
        ADD_FAILURE() << model.name() << " " << what << "[" << i
                      << "]: unstaged " << want[i] << ", staged " << got[i];
      }
    }
    EXPECT_EQ(differing, 0) << model.name() << " " << what;
  };

  std::vector<int> subset;
  for (int node = model.num_nodes() - 1; node >= 0; node -= 2)
    subset.push_back(node);
  const size_t n = static_cast<size_t>(model.num_nodes());
  for (bool with_jacobian : {true, false}) {
    std::vector<double> pos(3 * n), jac(with_jacobian ? 3 * n * p : 0);
    std::vector<double> spos(pos.size(), nan), sjac(jac.size(), nan);
    double* j = with_jacobian ? jac.data() : nullptr;
    double* sj = with_jacobian ? sjac.data() : nullptr;
    model.Evaluate(merged.data(), pos.data(), j);
    model.EvaluatePrepared(*state, dynamic_only.data(), spos.data(), sj);
    expect_same(pos, spos, "EvaluatePrepared positions");
    expect_same(jac, sjac, "EvaluatePrepared jacobian");

    const size_t m = subset.size();
    std::vector<double> npos(3 * m), njac(with_jacobian ? 3 * m * p : 0);
    std::vector<double> snpos(npos.size(), nan), snjac(njac.size(), nan);
    model.EvaluateNodes(subset, merged.data(), npos.data(),
                        with_jacobian ? njac.data() : nullptr);
    model.EvaluatePreparedNodes(*state, subset, dynamic_only.data(),
                                snpos.data(),
                                with_jacobian ? snjac.data() : nullptr);
    expect_same(npos, snpos, "EvaluatePreparedNodes positions");
    expect_same(njac, snjac, "EvaluatePreparedNodes jacobian");

    for (int lod = 0; lod < static_cast<int>(model.lods().size()); ++lod) {
      const size_t k = model.lods()[lod].nodes.size();
      std::vector<double> lpos(3 * k), ljac(with_jacobian ? 3 * k * p : 0);
      std::vector<double> slpos(lpos.size(), nan), sljac(ljac.size(), nan);
      model.EvaluateLod(lod, merged.data(), lpos.data(),
                        with_jacobian ? ljac.data() : nullptr);
      model.EvaluatePreparedLod(*state, lod, dynamic_only.data(),
                                slpos.data(),
                                with_jacobian ? sljac.data() : nullptr);
      expect_same(lpos, slpos, "EvaluatePreparedLod positions");
      expect_same(ljac, sljac, "EvaluatePreparedLod jacobian");
    }
  }
}

}  // namespace dag_test

#endif  // DAG_TESTS_RUNTIME_TEST_UTIL_H_
