// The two DAGs of the paper's cube (Figures 2 and 3) are the same model: every
// position and Jacobian entry agrees, whatever the parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "cube_ghost.h"
#include "cube_simple.h"

using dag_models::CubeGhost;
using dag_models::CubeSimple;

TEST(CubeSimpleAndGhost, SameInterface) {
  ASSERT_EQ(CubeSimple::kNumParams, CubeGhost::kNumParams);
  ASSERT_EQ(CubeSimple::kNumNodes, CubeGhost::kNumNodes);
  ASSERT_EQ(CubeSimple::kNumTriangles, CubeGhost::kNumTriangles);
  for (int i = 0; i < CubeSimple::kNumParams; ++i) {
    EXPECT_STREQ(CubeSimple::kParamNames[i], CubeGhost::kParamNames[i]);
  }
}

TEST(CubeSimpleAndGhost, EveryOutputAgrees) {
  const int P = CubeSimple::kNumParams, rows = 3 * CubeSimple::kNumNodes;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> size(0.01, 100.0);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> q(P);
    for (double& x : q) x = size(rng);
    std::vector<double> ps(rows), pg(rows), js(rows * P), jg(rows * P);
    CubeSimple::Evaluate(q.data(), ps.data(), js.data());
    CubeGhost::Evaluate(q.data(), pg.data(), jg.data());
    for (int r = 0; r < rows; ++r) {
      EXPECT_NEAR(ps[r], pg[r], 1e-12 * (1 + std::abs(ps[r])));
    }
    for (int r = 0; r < rows * P; ++r) EXPECT_NEAR(js[r], jg[r], 1e-12);
  }
}
