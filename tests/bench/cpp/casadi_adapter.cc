// CasADi's generated C (casadi.CodeGenerator) for positions and the transposed dense
// Jacobian. Compiled with -DCASADI_HEADER="x.h" -DCASADI_NAME=x.
#include <vector>

#include "bench.h"
extern "C" {
#include CASADI_HEADER
}

#define BENCH_CAT2(a, b) a##b
#define BENCH_CAT(a, b) BENCH_CAT2(a, b)

namespace {
std::vector<const casadi_real*> arg;
std::vector<casadi_real*> res;
std::vector<casadi_int> iw;
std::vector<casadi_real> w;

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "casadi";
  v.variant = "dense";
  v.init = [] {
    casadi_int n_arg, n_res, n_iw, n_w;
    BENCH_CAT(CASADI_NAME, _work)(&n_arg, &n_res, &n_iw, &n_w);
    arg.resize(n_arg > 1 ? n_arg : 1);
    res.resize(n_res > 2 ? n_res : 2);
    iw.resize(n_iw + 1);
    w.resize(n_w + 1);
  };
  v.eval = [](const double* q, double* p, double* j) {
    arg[0] = q;
    res[0] = p;
    res[1] = j;
    CASADI_NAME(arg.data(), res.data(), iw.data(), w.data(), 0);
  };
  return v;
}());
}  // namespace
