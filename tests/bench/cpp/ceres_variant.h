// The Ceres AutoDiff variant of every ceres_*.cc: what a Ceres user writes around the
// templated functor of the model (ceres::AutoDiffCostFunction<Functor, DYNAMIC, P> with
// 3N residuals, evaluated into the harness's buffers), written once here so that each
// ceres_*.cc holds only its model's functor.
#ifndef DAG_BENCH_CERES_VARIANT_H_
#define DAG_BENCH_CERES_VARIANT_H_

#include <ceres/ceres.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "bench.h"

namespace bench {

// What a ceres_*.cc's `make` returns: its functor and the number of nodes it computes.
template <typename Functor>
struct CeresFunctor {
  std::unique_ptr<Functor> functor;
  int nodes = 0;
};

// The variant ceres_autodiff/dense for a functor of P parameters. `make` (no arguments,
// returning a CeresFunctor) runs in the variant's init, once the model is known, so it
// may read the model's files; the model must have P parameters and the functor's number
// of nodes, or init throws naming `source`.
template <int P, typename Make>
Variant CeresAutoDiffVariant(std::string source, Make make) {
  using Functor = typename decltype(make().functor)::element_type;
  using Cost = ceres::AutoDiffCostFunction<Functor, ceres::DYNAMIC, P>;
  // shared by the two closures; filled by init
  auto cost = std::make_shared<std::unique_ptr<Cost>>();
  Variant v;
  v.tool = "ceres_autodiff";
  v.variant = "dense";
  v.init = [cost, source, make] {
    if (Model().num_params != P)
      throw std::runtime_error(source + ": the model has " +
                               std::to_string(Model().num_params) +
                               " parameters, the functor " + std::to_string(P));
    CeresFunctor<Functor> f = make();
    if (f.nodes != Model().num_nodes)
      throw std::runtime_error(source + ": the model has " +
                               std::to_string(Model().num_nodes) + " nodes, the functor " +
                               std::to_string(f.nodes));
    // the cost function owns its functor
    *cost = std::make_unique<Cost>(f.functor.release(), 3 * f.nodes);
  };
  v.eval = [cost, source](const double* q, double* positions, double* jacobian) {
    const double* params[1] = {q};
    double* jacobians[1] = {jacobian};
    if (!(*cost)->Evaluate(params, positions, jacobians))
      throw std::runtime_error(source + ": the functor failed");
  };
  return v;
}

}  // namespace bench

#endif  // DAG_BENCH_CERES_VARIANT_H_
