// The store bound: a plain write of as many bytes as Evaluate writes (3N positions and
// the dense 3N x P Jacobian), the floor of any evaluation that returns them. Two ways:
// ordinary stores (variant dense), which read each cache line for ownership before
// writing it once the output no longer fits in the caches, and non-temporal stores
// (variant streamed, x86-64 only), which do not.
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__) || defined(_M_X64)
#include <emmintrin.h>
#endif

#include "bench.h"

namespace {
std::size_t Positions() { return 3 * static_cast<std::size_t>(bench::Model().num_nodes); }
std::size_t Jacobian() { return Positions() * bench::Model().num_params; }

void Store(const double* q, double* p, double* j) {
  const std::size_t np = Positions(), nj = Jacobian();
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

#if defined(__x86_64__) || defined(_M_X64)
void StreamArray(double* d, std::size_t n, double v) {
  std::size_t i = 0;
  if (reinterpret_cast<std::uintptr_t>(d) % 16 != 0 && n > 0) d[i++] = v;
  const __m128d pair = _mm_set1_pd(v);
  for (; i + 2 <= n; i += 2) _mm_stream_pd(d + i, pair);
  if (i < n) d[i] = v;
}

void Stream(const double* q, double* p, double* j) {
  StreamArray(p, Positions(), q[0]);
  StreamArray(j, Jacobian(), q[0]);
  _mm_sfence();
}

bench::Registrar streamed([] {
  bench::Variant v;
  v.tool = "store_bound";
  v.variant = "streamed";
  v.eval = Stream;
  return v;
}());
#endif
}  // namespace
