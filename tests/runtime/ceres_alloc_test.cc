// The Ceres residuals allocate nothing when they read the cache's evaluation
// (Ceres evaluates every residual block at every solver point, on several
// threads). A program of its own: it replaces the global operator new to count
// the allocations of the calling thread.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include "dag/ceres_model.h"
#include "dag/core.h"
#include "fixture_generated_model.h"
#include "test_util.h"

namespace {
thread_local long allocations = 0;
}  // namespace

void* operator new(std::size_t size) {
  ++allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

// Allocations made by f() on this thread.
template <typename F>
long AllocationsOf(const F& f) {
  const long before = allocations;
  f();
  return allocations - before;
}

TEST(CeresAllocationTest, TheCounterSeesAllocations) {
  EXPECT_GE(AllocationsOf([] { std::make_unique<std::vector<int>>(10); }), 2);
}

void ExpectResidualsAllocateNothing(const dag::Model& model,
                                    dag::ModelEvaluationCache* cache) {
  dag::PinholeCamera camera =
      dag::PinholeCamera::FromFieldOfView(640, 480, 45.0);
  camera.LookAt(Eigen::Vector3d(0.5, 0.3, 6.0), Eigen::Vector3d(0.3, 0.0, 0.4),
                Eigen::Vector3d::UnitY());
  const int last = model.num_nodes() - 1;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  costs.push_back(std::make_unique<dag::PointResidual3D>(
      cache, last, Eigen::Vector3d(0.1, 0.2, 0.3)));
  costs.push_back(std::make_unique<dag::ProjectionResidual>(
      cache, last, camera, Eigen::Vector2d(300.0, 200.0)));
  const dag::SurfacePoint on_surface{{{0, 1, last}}, {{0.2, 0.5, 0.3}}};
  costs.push_back(std::make_unique<dag::ProjectionResidual>(
      cache, on_surface, camera, Eigen::Vector2d(300.0, 200.0)));
  costs.push_back(std::make_unique<dag::PointResidual3D>(
      cache, on_surface, Eigen::Vector3d(0.1, 0.2, 0.3)));
  costs.push_back(std::make_unique<dag::NodePairResidual>(cache, 0, last));

  std::vector<std::vector<double>> blocks(cache->num_blocks());
  std::vector<double*> jacobians(cache->num_blocks());
  for (int b = 0; b < cache->num_blocks(); ++b) {
    blocks[b].resize(3 * cache->block_sizes()[b]);
    jacobians[b] = blocks[b].data();
  }
  cache->PrepareForEvaluation(true, true);
  double residuals[3];
  for (const auto& cost : costs) {  // this thread's buffers grow once
    ASSERT_TRUE(cost->Evaluate(cache->blocks().data(), residuals,
                               jacobians.data()));
  }
  const int evaluations = cache->evaluations();
  for (size_t k = 0; k < costs.size(); ++k) {
    const ceres::CostFunction& cost = *costs[k];
    EXPECT_EQ(AllocationsOf([&] {
                for (int round = 0; round < 10; ++round) {
                  cost.Evaluate(cache->blocks().data(), residuals,
                                jacobians.data());
                  cost.Evaluate(cache->blocks().data(), residuals, nullptr);
                }
              }),
              0)
        << model.name() << ": residual " << k;
  }
  EXPECT_EQ(cache->evaluations(), evaluations);
}

TEST(CeresAllocationTest, ResidualsReadingTheCacheAllocateNothing) {
  const auto interpreted = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  dag::ModelEvaluationCache cache(*interpreted, interpreted->DefaultParams());
  ExpectResidualsAllocateNothing(*interpreted, &cache);

  const dag::GeneratedModel<dag_test_fixtures::FixtureStagedArm> arm("arm");
  dag::ModelEvaluationCache arm_cache(arm, {1.5, 0.3, 0.2});
  ExpectResidualsAllocateNothing(arm, &arm_cache);
}

// A tracker's cache evaluated again at new poses (the static shape prepared
// once) allocates nothing either, nor does a generated model's
// EvaluatePrepared*.
TEST(CeresAllocationTest, EvaluatingTheCacheAgainAllocatesNothing) {
  const dag::GeneratedModel<dag_test_fixtures::FixtureStagedArm> arm("arm");
  dag::ModelEvaluationCache cache(arm, {1.5, 0.3, 0.2}, {2, 0});
  cache.PrepareForEvaluation(true, true);
  EXPECT_EQ(AllocationsOf([&] {
              for (int round = 0; round < 10; ++round) {
                cache.blocks()[1][0] += 0.01;  // the global a
                cache.PrepareForEvaluation(round % 2 == 0, true);
              }
            }),
            0);
  EXPECT_EQ(cache.preparations(), 1);
}

}  // namespace
