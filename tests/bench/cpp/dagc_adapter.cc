// dagc's generated code: Evaluate (dense), EvaluateSparse and, where the generator
// provides it, the staged Prepare/EvaluatePrepared of the tracking case.
// Compiled with -DDAGC_HEADER="face.h" -DDAGC_CLASS=dag_models::Face [-DDAGC_STAGED].
// With -DDAGC_TAG="unscheduled": a second build of the model (other dagc options, its
// own namespace), whose dense Evaluate only is registered, as variant DAGC_TAG.
#include <stdexcept>

#include "bench.h"
#include DAGC_HEADER

namespace {
using M = DAGC_CLASS;

#ifdef DAGC_TAG
bench::Registrar tagged([] {
  bench::Variant v;
  v.tool = "dagc";
  v.variant = DAGC_TAG;
  v.init = [] {
    if (bench::Model().num_params != M::kNumParams ||
        bench::Model().num_nodes != M::kNumNodes)
      throw std::runtime_error("not the same model as dagc's dense build");
  };
  v.eval = [](const double* q, double* p, double* j) { M::Evaluate(q, p, j); };
  return v;
}());
#else

struct SetInfo {
  SetInfo() {
    bench::Model().num_params = M::kNumParams;
    bench::Model().num_nodes = M::kNumNodes;
  }
} set_info;

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "dagc";
  v.variant = "dense";
  v.eval = [](const double* q, double* p, double* j) { M::Evaluate(q, p, j); };
  return v;
}());

bench::Registrar sparse([] {
  bench::Variant v;
  v.tool = "dagc";
  v.variant = "sparse";
  v.sparse = true;
  v.row_start = M::kJacobianRowStart;
  v.cols = M::kJacobianCols;
  v.nonzeros = M::kJacobianNonZeros;
  v.eval = [](const double* q, double* p, double* j) { M::EvaluateSparse(q, p, j); };
  return v;
}());

#ifdef DAGC_STAGED
M::Prepared prepared;
bench::Registrar staged([] {
  bench::Variant v;
  v.tool = "dagc";
  v.variant = "staged";
  v.init = [] { M::Prepare(bench::Model().first_q.data(), &prepared); };
  v.eval = [](const double* q, double* p, double* j) {
    M::EvaluatePrepared(prepared, q, p, j);
  };
  return v;
}());
#endif
#endif  // DAGC_TAG
}  // namespace
