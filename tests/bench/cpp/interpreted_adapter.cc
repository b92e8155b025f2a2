// The runtime's interpreted DAG (the paper's cached recursive evaluation), loading the
// model's IR at run time: variant dense is dag::InterpretedModel::Evaluate.
//
// With -DBENCH_ORDER_STUDY, the paper's claim that a topological order alone makes the
// evaluation 35-45 % faster: the runtime's evaluator itself (dag::internal::DagEvaluator,
// no model wrapper), once visiting the DAG on demand from each output node (variant
// ondemand: every item asks for its operands, each computed once), once replaying the
// topological order recorded on its first evaluation (variant topological). Both copy
// the outputs the same way.
#include <memory>

#include "bench.h"
#include "dag/interpreted_model.h"

#ifdef BENCH_ORDER_STUDY
#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "ir_dag.h"
#endif

namespace {
std::unique_ptr<dag::InterpretedModel> model;

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "interpreted";
  v.variant = "dense";
  v.init = [] { model = dag::LoadIr(bench::Model().ir_path); };
  v.eval = [](const double* q, double* p, double* j) { model->Evaluate(q, p, j); };
  return v;
}());

#ifdef BENCH_ORDER_STUDY
using dag::internal::DagEvaluator;

struct Study {
  dag::internal::IrDag dag;
  std::unique_ptr<DagEvaluator> evaluator;
};

std::unique_ptr<Study> Load(DagEvaluator::Order order) {
  std::ifstream in(bench::Model().ir_path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  auto s = std::make_unique<Study>();
  s->dag = dag::internal::ParseIr(text.str(), bench::Model().ir_path).dag;
  s->evaluator = std::make_unique<DagEvaluator>(s->dag);
  s->evaluator->set_order(order);
  return s;
}

void Evaluate(const Study& s, const double* q, double* positions, double* jacobian) {
  const std::vector<int>& outputs = s.dag.outputs;
  const size_t P = static_cast<size_t>(s.dag.num_params);
  s.evaluator->Evaluate(q, outputs, true);
  for (size_t k = 0; k < outputs.size(); ++k) {
    const double* p = s.evaluator->position(outputs[k]);
    for (int axis = 0; axis < 3; ++axis) {
      positions[3 * k + axis] = p[axis];
      const double* row = s.evaluator->jacobian_row(outputs[k], axis);
      std::copy(row, row + P, jacobian + (3 * k + axis) * P);
    }
  }
}

std::unique_ptr<Study> on_demand, topological;

bench::Registrar on_demand_variant([] {
  bench::Variant v;
  v.tool = "interpreted";
  v.variant = "ondemand";
  v.init = [] { on_demand = Load(DagEvaluator::Order::kOnDemand); };
  v.eval = [](const double* q, double* p, double* j) { Evaluate(*on_demand, q, p, j); };
  return v;
}());

bench::Registrar topological_variant([] {
  bench::Variant v;
  v.tool = "interpreted";
  v.variant = "topological";
  v.init = [] { topological = Load(DagEvaluator::Order::kTopological); };
  v.eval = [](const double* q, double* p, double* j) { Evaluate(*topological, q, p, j); };
  return v;
}());
#endif
}  // namespace
