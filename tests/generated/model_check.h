// Checks of one generated model (a struct of dagc's generated API) against the
// reference results that make_reference.py wrote with `dagc eval`, and of its
// Jacobians against central finite differences.
#ifndef DAG_TESTS_GENERATED_MODEL_CHECK_H_
#define DAG_TESTS_GENERATED_MODEL_CHECK_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace dag_test {

struct LodResult {
  int size = 0;
  std::vector<double> pos, jac;
};

struct Case {
  std::string label;
  std::vector<double> q, pos, jac;
  std::vector<LodResult> lods;
};

struct Reference {
  std::string model;
  int params = 0, nodes = 0;
  std::vector<Case> cases;
};

inline std::vector<double> Numbers(std::istringstream& in) {
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

inline Reference ReadReference(const std::string& path) {
  Reference ref;
  std::ifstream file(path);
  EXPECT_TRUE(file.good()) << "cannot read " << path;
  std::string line;
  LodResult* lod = nullptr;
  while (std::getline(file, line)) {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "model") {
      in >> ref.model >> ref.params >> ref.nodes;
    } else if (key == "case") {
      ref.cases.emplace_back();
      in >> ref.cases.back().label;
      lod = nullptr;
    } else if (key == "q") {
      ref.cases.back().q = Numbers(in);
    } else if (key == "lod") {
      int index = 0;
      ref.cases.back().lods.emplace_back();
      lod = &ref.cases.back().lods.back();
      in >> index >> lod->size;
    } else if (key == "pos") {
      (lod ? lod->pos : ref.cases.back().pos) = Numbers(in);
    } else if (key == "jac") {
      (lod ? lod->jac : ref.cases.back().jac) = Numbers(in);
    }
  }
  return ref;
}

// |a - b| <= tol * max(1, |b|) for every entry; reports the first few that are not.
inline ::testing::AssertionResult Near(const std::vector<double>& a,
                                       const std::vector<double>& b, double tol) {
  if (a.size() != b.size()) {
    return ::testing::AssertionFailure()
           << "size " << a.size() << " != " << b.size();
  }
  int bad = 0;
  std::ostringstream msg;
  for (size_t i = 0; i < a.size(); ++i) {
    const double err = std::abs(a[i] - b[i]);
    if (!(err <= tol * std::max(1.0, std::abs(b[i])))) {
      if (++bad <= 5) {
        msg << " [" << i << "] " << a[i] << " vs " << b[i] << ";";
      }
    }
  }
  if (bad == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << bad << " entries differ:" << msg.str();
}

// Evaluate, EvaluateSparse, EvaluatePrepared and EvaluateLod against `dagc eval`.
template <typename M>
void CheckReference(const std::string& path, double tol = 1e-9) {
  const Reference ref = ReadReference(path);
  ASSERT_EQ(ref.params, M::kNumParams);
  ASSERT_EQ(ref.nodes, M::kNumNodes);
  ASSERT_FALSE(ref.cases.empty());
  const int P = M::kNumParams, N = M::kNumNodes, rows = 3 * N;
  for (const Case& c : ref.cases) {
    SCOPED_TRACE(c.label);
    std::vector<double> pos(rows), jac(rows * P, -1.0);
    M::Evaluate(c.q.data(), pos.data(), nullptr);
    EXPECT_TRUE(Near(pos, c.pos, tol)) << "Evaluate, no Jacobian";
    M::Evaluate(c.q.data(), pos.data(), jac.data());
    EXPECT_TRUE(Near(pos, c.pos, tol)) << "Evaluate";
    EXPECT_TRUE(Near(jac, c.jac, tol)) << "Evaluate: Jacobian";

    // CSR: the values at the pattern, and nothing non-zero outside it.
    std::vector<double> values(M::kJacobianNonZeros + 1);
    std::vector<double> from_sparse(rows * P, 0.0);
    M::EvaluateSparse(c.q.data(), pos.data(), values.data());
    EXPECT_TRUE(Near(pos, c.pos, tol)) << "EvaluateSparse";
    ASSERT_EQ(M::kJacobianRowStart[0], 0);
    ASSERT_EQ(M::kJacobianRowStart[rows], M::kJacobianNonZeros);
    for (int r = 0; r < rows; ++r) {
      for (int k = M::kJacobianRowStart[r]; k < M::kJacobianRowStart[r + 1]; ++k) {
        ASSERT_GE(M::kJacobianCols[k], 0);
        ASSERT_LT(M::kJacobianCols[k], P);
        if (k > M::kJacobianRowStart[r]) {
          ASSERT_LT(M::kJacobianCols[k - 1], M::kJacobianCols[k]) << "row " << r;
        }
        from_sparse[r * P + M::kJacobianCols[k]] = values[k];
      }
    }
    EXPECT_TRUE(Near(from_sparse, c.jac, tol)) << "EvaluateSparse: Jacobian";

    // Staged: Prepare sees only the static entries, EvaluatePrepared the others.
    std::vector<double> q_static(c.q), q_moving(c.q);
    for (int i = 0; i < P; ++i) {
      const bool is_static = std::string(M::kParamKinds[i]) == "static";
      (is_static ? q_moving : q_static)[i] = 1e6 + i;  // must not be read
    }
    typename M::Prepared prepared;
    M::Prepare(q_static.data(), &prepared);
    std::vector<double> ppos(rows), pjac(rows * P, -1.0);
    M::EvaluatePrepared(prepared, q_moving.data(), ppos.data(), nullptr);
    EXPECT_TRUE(Near(ppos, c.pos, tol)) << "EvaluatePrepared, no Jacobian";
    M::EvaluatePrepared(prepared, q_moving.data(), ppos.data(), pjac.data());
    EXPECT_TRUE(Near(ppos, c.pos, tol)) << "EvaluatePrepared";
    EXPECT_TRUE(Near(pjac, c.jac, tol)) << "EvaluatePrepared: Jacobian";

    ASSERT_EQ(static_cast<int>(c.lods.size()), M::kNumLods);
    for (int l = 0; l < M::kNumLods; ++l) {
      SCOPED_TRACE(M::kLodNames[l]);
      const int n = M::kLodSizes[l];
      ASSERT_EQ(n, c.lods[l].size);
      std::vector<double> lpos(3 * n), ljac(3 * n * P, -1.0);
      M::EvaluateLod(l, c.q.data(), lpos.data(), nullptr);
      EXPECT_TRUE(Near(lpos, c.lods[l].pos, tol)) << "EvaluateLod, no Jacobian";
      M::EvaluateLod(l, c.q.data(), lpos.data(), ljac.data());
      EXPECT_TRUE(Near(lpos, c.lods[l].pos, tol)) << "EvaluateLod";
      EXPECT_TRUE(Near(ljac, c.lods[l].jac, tol)) << "EvaluateLod: Jacobian";
      for (int k = 0; k < n; ++k) {
        const int node = M::kLodNodes[l][k];
        for (int a = 0; a < 3; ++a) {
          EXPECT_EQ(lpos[3 * k + a], pos[3 * node + a]) << "lod row " << k;
        }
      }
    }
  }
}

// A buffer of `n` doubles (NaN) whose first entry is 8 bytes past a 16-byte boundary:
// the generated code must not assume the caller's alignment (non-temporal stores of
// pairs of entries need 16 bytes, and fall back to single entries).
class Misaligned {
 public:
  explicit Misaligned(size_t n) : storage_(n + 3, NAN) {
    double* p = storage_.data();
    while (reinterpret_cast<std::uintptr_t>(p) % 16 != 8) ++p;
    data_ = p;
    size_ = n;
  }
  double* data() { return data_; }
  std::vector<double> values() const { return std::vector<double>(data_, data_ + size_); }

 private:
  std::vector<double> storage_;
  double* data_ = nullptr;
  size_t size_ = 0;
};

// Evaluate, EvaluateSparse, EvaluatePrepared and EvaluateLod into misaligned buffers
// against `dagc eval`.
template <typename M>
void CheckMisaligned(const std::string& path, double tol = 1e-9) {
  const Reference ref = ReadReference(path);
  const int P = M::kNumParams, N = M::kNumNodes, rows = 3 * N;
  ASSERT_FALSE(ref.cases.empty());
  for (const Case& c : ref.cases) {
    SCOPED_TRACE(c.label);
    Misaligned pos(rows), jac(rows * P), values(M::kJacobianNonZeros);
    M::Evaluate(c.q.data(), pos.data(), jac.data());
    EXPECT_TRUE(Near(pos.values(), c.pos, tol)) << "Evaluate";
    EXPECT_TRUE(Near(jac.values(), c.jac, tol)) << "Evaluate: Jacobian";
    Misaligned spos(rows);
    M::EvaluateSparse(c.q.data(), spos.data(), values.data());
    EXPECT_TRUE(Near(spos.values(), c.pos, tol)) << "EvaluateSparse";
    std::vector<double> from_sparse(rows * P, 0.0);
    const std::vector<double> v = values.values();
    for (int r = 0; r < rows; ++r) {
      for (int k = M::kJacobianRowStart[r]; k < M::kJacobianRowStart[r + 1]; ++k) {
        from_sparse[r * P + M::kJacobianCols[k]] = v[k];
      }
    }
    EXPECT_TRUE(Near(from_sparse, c.jac, tol)) << "EvaluateSparse: Jacobian";
    typename M::Prepared prepared;
    M::Prepare(c.q.data(), &prepared);
    Misaligned ppos(rows), pjac(rows * P);
    M::EvaluatePrepared(prepared, c.q.data(), ppos.data(), pjac.data());
    EXPECT_TRUE(Near(pjac.values(), c.jac, tol)) << "EvaluatePrepared: Jacobian";
    for (int l = 0; l < M::kNumLods; ++l) {
      SCOPED_TRACE(M::kLodNames[l]);
      const int n = M::kLodSizes[l];
      Misaligned lpos(3 * n), ljac(3 * n * P);
      M::EvaluateLod(l, c.q.data(), lpos.data(), ljac.data());
      EXPECT_TRUE(Near(lpos.values(), c.lods[l].pos, tol)) << "EvaluateLod";
      EXPECT_TRUE(Near(ljac.values(), c.lods[l].jac, tol)) << "EvaluateLod: Jacobian";
    }
  }
}

// The Jacobian of Evaluate against central finite differences of its positions,
// extrapolated (Richardson: (4 D(h) - D(2h)) / 3, error O(h^4), rounding 1.5 times
// that of D(h)). Plain central differences are off by h^2/6 times the third
// derivative, which is not small for a parameter whose natural scale is far below 1:
// the hand's gains (0.01 radians per count, h = 1e-6) turn a joint by (raw - offset),
// up to 300 counts in the random cases, and their third derivative at a fingertip
// reaches 1e8 mm -- 2e-5 off an entry of 0.2, against a tolerance of 1e-6.
template <typename M>
void CheckFiniteDifferences(const std::string& path, double tol = 1e-6) {
  const Reference ref = ReadReference(path);
  const int P = M::kNumParams, rows = 3 * M::kNumNodes;
  for (const Case& c : ref.cases) {
    SCOPED_TRACE(c.label);
    std::vector<double> pos(rows), jac(rows * P), fd(rows * P);
    M::Evaluate(c.q.data(), pos.data(), jac.data());
    std::vector<double> q(c.q), plus(rows), minus(rows), wide(rows);
    for (int i = 0; i < P; ++i) {
      const double h = 1e-6 * std::max(1.0, std::abs(c.q[i]));
      for (const double step : {2 * h, h}) {
        q[i] = c.q[i] + step;
        M::Evaluate(q.data(), plus.data(), nullptr);
        q[i] = c.q[i] - step;
        M::Evaluate(q.data(), minus.data(), nullptr);
        q[i] = c.q[i];
        for (int r = 0; r < rows; ++r) {
          const double d = (plus[r] - minus[r]) / (2 * step);
          if (step != h) {
            wide[r] = d;
          } else {
            fd[r * P + i] = (4 * d - wide[r]) / 3;
          }
        }
      }
    }
    EXPECT_TRUE(Near(jac, fd, tol)) << "Jacobian vs central differences";
  }
}

}  // namespace dag_test

#endif  // DAG_TESTS_GENERATED_MODEL_CHECK_H_
