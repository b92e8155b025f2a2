// Test driver for generated models (tests/backend/harness.py): reads parameter vectors on
// stdin and prints every entry point's results, one labelled line each.
#include <cmath>
#include <cstdio>
#include <vector>

#include MODEL_HEADER

using M = MODEL_TYPE;

static void Print(const char* label, const std::vector<double>& v) {
  std::printf("%s", label);
  for (double x : v) std::printf(" %.17g", x);
  std::printf("\n");
}

int main() {
  int count = 0;
  if (std::scanf("%d", &count) != 1) return 1;
  const int P = M::kNumParams, N = M::kNumNodes;
  Print("RS", std::vector<double>(M::kJacobianRowStart,
                                  M::kJacobianRowStart + 3 * N + 1));
  Print("JC", std::vector<double>(M::kJacobianCols,
                                  M::kJacobianCols + M::kJacobianNonZeros));
  for (int c = 0; c < count; ++c) {
    std::vector<double> q(P);
    for (double& x : q) {
      if (std::scanf("%lf", &x) != 1) return 1;
    }
    // Outputs start as NaN: every entry must be written.
    std::vector<double> pos(3 * N, NAN), jac(3 * N * P + 1, NAN),
        sp(M::kJacobianNonZeros + 1, NAN);
    M::Evaluate(q.data(), pos.data(), nullptr);
    Print("P0", pos);
    M::Evaluate(q.data(), pos.data(), jac.data());
    jac.pop_back();
    Print("P", pos);
    Print("J", jac);
    std::vector<double> sp0(3 * N, NAN);
    M::EvaluateSparse(q.data(), sp0.data(), nullptr);  // positions only
    Print("SP0", sp0);
    M::EvaluateSparse(q.data(), pos.data(), sp.data());
    sp.pop_back();
    Print("SP", pos);
    Print("S", sp);
    M::Prepared prepared;
    std::vector<double> qs(P, 0.0), qd(P, 0.0);
    for (int i = 0; i < P; ++i) {
      const bool is_static = M::kParamKinds[i][0] == 's';
      (is_static ? qs : qd)[i] = q[i];
      // Entries the staged functions must ignore get garbage.
      (is_static ? qd : qs)[i] = 1e6 + i;
    }
    M::Prepare(qs.data(), &prepared);
    std::vector<double> rpos(3 * N, NAN), rjac(3 * N * P, NAN);
    M::EvaluatePrepared(prepared, qd.data(), rpos.data(), nullptr);
    Print("RP0", rpos);
    M::EvaluatePrepared(prepared, qd.data(), rpos.data(), rjac.data());
    Print("RP", rpos);
    Print("RJ", rjac);
    for (int l = 0; l < M::kNumLods; ++l) {
      const int n = M::kLodSizes[l];
      std::vector<double> lp(3 * n, NAN), lj(3 * n * P, NAN);
      M::EvaluateLod(l, q.data(), lp.data(), nullptr);
      Print("LP0", lp);
      M::EvaluateLod(l, q.data(), lp.data(), lj.data());
      Print("LP", lp);
      Print("LJ", lj);
    }
  }
  return 0;
}
