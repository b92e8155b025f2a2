// The interpreted DAG's two ways of visiting the DAG (ir_dag.h, DagEvaluator::Order):
// the recorded topological order computes exactly what the on-demand visit computes,
// and records again when the node set changes.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "ir_dag.h"
#include "test_util.h"

namespace {
using dag::internal::DagEvaluator;

dag::internal::IrDag Load(const std::string& name) {
  std::ifstream in(dag_test::DataPath(name));
  std::ostringstream text;
  text << in.rdbuf();
  return dag::internal::ParseIr(text.str(), name).dag;
}

// Positions and Jacobian rows of `nodes` after one evaluation.
std::vector<double> Values(const DagEvaluator& e, const std::vector<int>& nodes,
                           int num_params) {
  std::vector<double> out;
  for (int n : nodes) {
    out.insert(out.end(), e.position(n), e.position(n) + 3);
    for (int a = 0; a < 3; ++a)
      out.insert(out.end(), e.jacobian_row(n, a), e.jacobian_row(n, a) + num_params);
  }
  return out;
}

TEST(EvaluationOrderTest, TopologicalOrderComputesWhatOnDemandComputes) {
  const dag::internal::IrDag dag = Load("all_kinds.json");
  DagEvaluator on_demand(dag), ordered(dag);
  ordered.set_order(DagEvaluator::Order::kTopological);
  const std::vector<int> subset = {dag.outputs[5], dag.outputs[0]};
  const int P = dag.num_params;
  for (int round = 0; round < 3; ++round) {
    std::vector<double> q(P);
    for (int j = 0; j < P; ++j) q[j] = 0.3 + 0.11 * j - 0.07 * round * (j % 3);
    // every node, then a subset (recorded anew), then every node again
    for (const std::vector<int>* nodes : {&dag.outputs, &subset, &dag.outputs}) {
      on_demand.Evaluate(q.data(), *nodes, true);
      ordered.Evaluate(q.data(), *nodes, true);
      EXPECT_EQ(Values(ordered, *nodes, P), Values(on_demand, *nodes, P));
    }
  }
}

}  // namespace
