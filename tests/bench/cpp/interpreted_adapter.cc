// The runtime's interpreted DAG (the paper's cached recursive evaluation), loading the
// model's IR at run time.
#include <memory>

#include "bench.h"
#include "dag/interpreted_model.h"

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
}  // namespace
