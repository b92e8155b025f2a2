// SymForce's generated C++ (symforce.codegen.Codegen): positions and the transposed
// dense Jacobian as fixed-size Eigen matrices, which for a model of N nodes are
// (3N x 1) and (P x 3N) -- far past Eigen's stack limit, so they live on the heap here.
// Compiled with -DSYMFORCE_HEADER="x.h" -DSYMFORCE_FUNC=sym::X -DBENCH_P=.. -DBENCH_R=..
#define EIGEN_STACK_ALLOCATION_LIMIT 0
#include <Eigen/Core>
#include <memory>

#include "bench.h"
#include SYMFORCE_HEADER

namespace {
using Q = Eigen::Matrix<double, BENCH_P, 1>;
using Pos = Eigen::Matrix<double, BENCH_R, 1>;
using JacT = Eigen::Matrix<double, BENCH_P, BENCH_R>;

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "symforce";
  v.variant = "dense";
  v.eval = [](const double* q, double* p, double* j) {
    // Eigen::Map keeps the call free of copies: the outputs are written in place.
    Eigen::Map<const Q> qm(q);
    Eigen::Map<Pos> pm(p);
    Eigen::Map<JacT> jm(j);
    Q qv = qm;
    SYMFORCE_FUNC<double>(qv, reinterpret_cast<Pos*>(pm.data()),
                          reinterpret_cast<JacT*>(jm.data()));
  };
  return v;
}());
}  // namespace
