// The store bound: a plain write of as many bytes as Evaluate writes (3N positions and
// the dense 3N x P Jacobian), the floor of any evaluation that returns them.
#include <cstddef>

#include "bench.h"

namespace {
void Store(const double* q, double* p, double* j) {
  const std::size_t np = 3 * static_cast<std::size_t>(bench::Model().num_nodes);
  const std::size_t nj = np * bench::Model().num_params;
  const double v = q[0];
  for (std::size_t i = 0; i < np; ++i) p[i] = v;
  for (std::size_t i = 0; i < nj; ++i) j[i] = v;
}

bench::Registrar dense([] {
  bench::Variant v;
  v.tool = "store_bound";
  v.variant = "dense";
  v.eval = Store;
  return v;
}());
}  // namespace
