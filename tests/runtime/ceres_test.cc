// Ceres integration: every cost function through ceres::GradientChecker, block
// handling, one model evaluation per solver point, solves, degenerate inputs.
#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

#include "dag/dag.h"
#include "fixture_generated_model.h"
#include "test_util.h"

namespace {

// The all_kinds IR: static s0, global quaternion q[0..3] and t[0..2], local l0,
// l1.
std::unique_ptr<dag::InterpretedModel> AllKinds() {
  return dag::LoadIr(dag_test::DataPath("all_kinds.json"));
}

dag::PinholeCamera Camera() {
  dag::PinholeCamera camera =
      dag::PinholeCamera::FromFieldOfView(640, 480, 45.0);
  camera.LookAt(Eigen::Vector3d(0.5, 0.3, 6.0), Eigen::Vector3d(0.3, 0.0, 0.4),
                Eigen::Vector3d::UnitY());
  return camera;
}

// Probes the cost function at the cache's current values with GradientChecker.
void ExpectGradientCheckPasses(const ceres::CostFunction& cost,
                               const dag::ModelEvaluationCache& cache) {
  ceres::NumericDiffOptions numeric;
  // Ridders' first step is 32 times this relative size; the default (1e-2)
  // would step across the kinks the test model has on purpose (abs, min, max,
  // mod).
  numeric.ridders_relative_initial_step_size = 1e-4;
  const std::vector<const ceres::Manifold*>* euclidean = nullptr;
  ceres::GradientChecker checker(&cost, euclidean, numeric);
  ceres::GradientChecker::ProbeResults results;
  std::vector<const double*> parameters(cache.blocks().begin(),
                                        cache.blocks().end());
  EXPECT_TRUE(checker.Probe(parameters.data(), 1e-6, &results))
      << results.error_log;
  EXPECT_TRUE(results.return_value);
}

TEST(CeresModelTest, BlocksFollowTheParameterKinds) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  ASSERT_EQ(cache.num_blocks(), 3);
  EXPECT_EQ(cache.block_sizes(), (std::vector<int>{1, 7, 2}));
  EXPECT_EQ(cache.block_kind(1), dag::ParamKind::kGlobal);
  EXPECT_EQ(cache.block(dag::ParamKind::kStatic), cache.blocks()[0]);
  EXPECT_EQ(cache.BlockOfParam(8), 2);
  EXPECT_EQ(cache.OffsetOfParam(8), 0);
  EXPECT_EQ(cache.Params(), model->DefaultParams());
  std::vector<double> q = model->DefaultParams();
  q[9] = 0.75;
  cache.SetParams(q);
  EXPECT_EQ(cache.blocks()[2][1], 0.75);

  const dag::GeneratedModel<dag_test_fixtures::FixturePoint> point("point");
  dag::ModelEvaluationCache only_global(point, {0.5});
  EXPECT_EQ(only_global.num_blocks(), 1);
  EXPECT_EQ(only_global.block(dag::ParamKind::kStatic), nullptr);
}

TEST(CeresModelTest, PointResidualPassesTheGradientChecker) {
  const auto model = AllKinds();
  std::vector<double> q = model->DefaultParams();
  q[9] = -0.2;
  dag::ModelEvaluationCache cache(*model, q);
  for (int node = 0; node < model->num_nodes(); ++node) {
    const dag::PointResidual3D cost(&cache, node,
                                    Eigen::Vector3d(0.1, 0.2, 0.3), 2.0);
    ExpectGradientCheckPasses(cost, cache);
  }
}

TEST(CeresModelTest, ProjectionResidualPassesTheGradientChecker) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  for (int node = 0; node < model->num_nodes(); ++node) {
    const dag::ProjectionResidual cost(&cache, node, Camera(),
                                       Eigen::Vector2d(300.0, 200.0), 0.5);
    ExpectGradientCheckPasses(cost, cache);
  }
}

TEST(CeresModelTest, GeneratedModelResidualsPassTheGradientChecker) {
  const dag::GeneratedModel<dag_test_fixtures::FixtureArm> model("arm");
  dag::ModelEvaluationCache cache(model, {1.5, 0.3, 0.2});
  const dag::PointResidual3D point(&cache, 2, Eigen::Vector3d(1.0, 1.0, 0.0));
  ExpectGradientCheckPasses(point, cache);
  const dag::ProjectionResidual projection(&cache, 1, Camera(),
                                           Eigen::Vector2d(320.0, 240.0));
  ExpectGradientCheckPasses(projection, cache);
}

TEST(CeresModelTest, PriorPassesTheGradientChecker) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  const dag::ParameterPrior prior(cache, {0, 8, 9, 2}, {1.0, 0.5, 0.0, 0.2},
                                  {0.1, 0.2, 0.3, 0.5});
  ExpectGradientCheckPasses(prior, cache);
  EXPECT_THROW(dag::ParameterPrior(cache, {0}, {1.0}, {0.0}),
               std::invalid_argument);
  EXPECT_THROW(dag::ParameterPrior(cache, {0}, {1.0}, {-1.0}),
               std::invalid_argument);
  EXPECT_THROW(dag::ParameterPrior(cache, {42}, {1.0}, {1.0}),
               std::invalid_argument);
  EXPECT_THROW(dag::ParameterPrior(cache, {0, 1}, {1.0}, {1.0}),
               std::invalid_argument);
}

// Ceres wants every entry of each requested Jacobian block written, and may ask
// for none or only some blocks.
TEST(CeresModelTest,
     EveryRequestedJacobianEntryIsWrittenAndNullBlocksAreSkipped) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  const dag::ProjectionResidual cost(&cache, 3, Camera(),
                                     Eigen::Vector2d(1.0, 2.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::vector<double>> full(3);
  std::vector<double*> jacobians(3);
  for (int b = 0; b < 3; ++b) {
    full[b].assign(2 * cache.block_sizes()[b], nan);
    jacobians[b] = full[b].data();
  }
  double residuals[2];
  ASSERT_TRUE(
      cost.Evaluate(cache.blocks().data(), residuals, jacobians.data()));
  for (int b = 0; b < 3; ++b) {
    for (double v : full[b]) EXPECT_TRUE(std::isfinite(v)) << "block " << b;
  }
  EXPECT_EQ(full[0].size(), 2u);
  // The static block's column is not zero (s0 scales the model) ...
  EXPECT_NE(full[0][0], 0.0);

  std::vector<double> only_local(2 * 2, nan);
  double* some[3] = {nullptr, nullptr, only_local.data()};
  double residuals2[2];
  ASSERT_TRUE(cost.Evaluate(cache.blocks().data(), residuals2, some));
  EXPECT_EQ(only_local, full[2]);
  ASSERT_TRUE(cost.Evaluate(cache.blocks().data(), residuals2, nullptr));
  EXPECT_EQ(residuals2[0], residuals[0]);
}

TEST(CeresModelTest, DegenerateInputsAreFailedEvaluationsNotNaN) {
  const auto model = AllKinds();
  std::vector<double> q = model->DefaultParams();
  for (int j = 1; j <= 4; ++j) q[j] = 0.0;  // a zero pose quaternion
  dag::ModelEvaluationCache cache(*model, q);
  double residuals[3];
  const int posed = model->FindNode("posed");
  const dag::PointResidual3D after_pose(&cache, posed, Eigen::Vector3d::Zero());
  EXPECT_FALSE(after_pose.Evaluate(cache.blocks().data(), residuals, nullptr));
  const dag::PointResidual3D before_pose(&cache, model->FindNode("mix"),
                                         Eigen::Vector3d::Zero());
  EXPECT_TRUE(before_pose.Evaluate(cache.blocks().data(), residuals, nullptr));

  // A node behind the camera.
  dag::ModelEvaluationCache fine(*model, model->DefaultParams());
  dag::PinholeCamera behind = Camera();
  behind.LookAt(Eigen::Vector3d(0.0, 0.0, -6.0),
                Eigen::Vector3d(0.0, 0.0, -12.0), Eigen::Vector3d::UnitY());
  const dag::ProjectionResidual hidden(&fine, 0, behind,
                                       Eigen::Vector2d(0.0, 0.0));
  EXPECT_FALSE(hidden.Evaluate(fine.blocks().data(), residuals, nullptr));

  // Residuals of nodes the cache does not evaluate, non-finite targets.
  dag::ModelEvaluationCache subset(*model, model->DefaultParams(), {1, 2});
  EXPECT_THROW(dag::PointResidual3D(&subset, 0, Eigen::Vector3d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(
      dag::PointResidual3D(&fine, 0, Eigen::Vector3d(0.0, std::nan(""), 0.0)),
      std::invalid_argument);
  EXPECT_THROW(dag::ModelEvaluationCache(*model, model->DefaultParams(), {99}),
               std::invalid_argument);
  EXPECT_THROW(
      dag::ModelEvaluationCache(*model, model->DefaultParams(), {1, 1}),
      std::invalid_argument);
  EXPECT_THROW(dag::ModelEvaluationCache(*model, {1.0}), std::invalid_argument);
}

// Fits pose and expression to 3-D targets made by the model itself, with the
// static shape held constant; the model is evaluated once per solver point.
TEST(CeresModelTest, SolvesPoseAndExpressionFromPointsEvaluatingOncePerPoint) {
  const auto model = AllKinds();
  std::vector<double> truth = model->DefaultParams();
  truth[5] += 0.05;  // t[0]
  truth[7] -= 0.1;   // t[2]
  truth[8] = 0.55;   // l0
  truth[9] = -0.15;  // l1
  truth[2] += 0.05;  // q[1]
  const dag::Evaluation target = model->EvaluateAt(truth);

  std::vector<double> start = model->DefaultParams();
  start[0] = truth[0];  // the static shape is known
  dag::ModelEvaluationCache cache(*model, start);
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  cache.HoldKindConstant(&problem, dag::ParamKind::kStatic);
  // Every node but "free", whose fmod of a pose parameter jumps.
  for (int node = 0; node < model->num_nodes(); ++node) {
    if (model->node_names()[node] == "free") continue;
    problem.AddResidualBlock(
        new dag::PointResidual3D(
            &cache, node,
            Eigen::Vector3d(target.positions[3 * node],
                            target.positions[3 * node + 1],
                            target.positions[3 * node + 2])),
        nullptr, cache.blocks());
  }
  dag::SetBoundsFromModel(&problem, cache);
  ceres::Solver::Options options;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
  EXPECT_LT(summary.final_cost, 1e-20) << summary.BriefReport();
  const std::vector<double> q = cache.Params();
  EXPECT_EQ(q[0], truth[0]);  // held constant
  EXPECT_NEAR(q[8], truth[8], 1e-6);
  EXPECT_NEAR(q[9], truth[9], 1e-6);
  // One evaluation per point Ceres evaluated, however many residual blocks read
  // it.
  EXPECT_LE(cache.evaluations(), summary.num_residual_evaluations +
                                     summary.num_jacobian_evaluations + 1);
  EXPECT_LT(cache.evaluations(), 2 * (summary.iterations.size() + 2) + 5);
}

TEST(CeresModelTest, SolvesPoseFromProjectionsOfVisibleNodes) {
  const auto model = AllKinds();
  std::vector<double> truth = model->DefaultParams();
  truth[5] += 0.08;
  truth[6] -= 0.05;
  truth[8] = 0.4;
  const dag::Evaluation target = model->EvaluateAt(truth);
  const dag::PinholeCamera camera = Camera();

  const std::vector<int> visible = {1, 2, 3, 4, 5};
  std::vector<double> start = model->DefaultParams();
  dag::ModelEvaluationCache cache(*model, start, visible);
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  cache.HoldKindConstant(&problem, dag::ParamKind::kStatic);
  // Hold the quaternion and l1 too: 5 nodes x 2 = 10 residuals for 4 unknowns.
  cache.HoldParamsConstant(&problem, {1, 2, 3, 4, 9});
  for (int node : visible) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(camera.Project(Eigen::Vector3d(target.positions[3 * node],
                                               target.positions[3 * node + 1],
                                               target.positions[3 * node + 2]),
                               &uv));
    problem.AddResidualBlock(
        new dag::ProjectionResidual(&cache, node, camera, uv), nullptr,
        cache.blocks());
  }
  dag::SetBoundsFromModel(&problem, cache);
  ceres::Solver::Options options;
  options.num_threads = 2;  // the residuals read the cache concurrently
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
  const std::vector<double> q = cache.Params();
  for (int j : {1, 2, 3, 4, 9})
    EXPECT_EQ(q[j], start[j]) << model->param(j).name;
  EXPECT_NEAR(q[5], truth[5], 1e-6);
  EXPECT_NEAR(q[6], truth[6], 1e-6);
  EXPECT_NEAR(q[7], truth[7], 1e-6);
  EXPECT_NEAR(q[8], truth[8], 1e-6);
}

TEST(CeresModelTest, BoundsAndPriorsComeFromTheDeclarations) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  ceres::Problem problem;
  cache.AddParameterBlocks(&problem);
  dag::SetBoundsFromModel(&problem, cache);
  EXPECT_EQ(problem.GetParameterLowerBound(cache.blocks()[0], 0), 0.5);
  EXPECT_EQ(problem.GetParameterUpperBound(cache.blocks()[0], 0), 2.0);
  EXPECT_EQ(problem.GetParameterLowerBound(cache.blocks()[2], 0), 0.0);
  EXPECT_EQ(problem.GetParameterUpperBound(cache.blocks()[2], 1), 1.0);
  EXPECT_LT(problem.GetParameterLowerBound(cache.blocks()[1], 0),
            -1e300);  // unbounded

  // A prior alone on the local block: it pulls the locals to their defaults.
  std::vector<double> q = model->DefaultParams();
  q[8] = 0.9;
  q[9] = 0.5;
  cache.SetParams(q);
  ASSERT_NE(
      dag::AddPriorFromModel(&problem, &cache, dag::ParamKind::kLocal, 0.1),
      nullptr);
  EXPECT_EQ(
      dag::AddPriorFromModel(&problem, &cache, dag::ParamKind::kGlobal, 0.1),
      nullptr);
  ceres::Solver::Options options;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  EXPECT_NEAR(cache.Params()[8], model->param(8).default_value, 1e-8);
  EXPECT_NEAR(cache.Params()[9], model->param(9).default_value, 1e-8);
}

// A parameter's sigma given outright replaces the relative one for it alone.
TEST(CeresModelTest, PriorFromModelTakesAbsoluteSigmas) {
  const auto model = AllKinds();
  std::vector<double> q = model->DefaultParams();
  q[8] += 0.3;
  q[9] += 0.2;
  dag::ModelEvaluationCache cache(*model, q);
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  const ceres::ResidualBlockId prior =
      dag::AddPriorFromModel(&problem, &cache, dag::ParamKind::kLocal, 0.1, {{8, 0.15}});
  ASSERT_NE(prior, nullptr);
  double residuals[2];
  ASSERT_TRUE(problem.EvaluateResidualBlock(prior, false, nullptr, residuals, nullptr));
  EXPECT_NEAR(residuals[0], 0.3 / 0.15, 1e-12);
  EXPECT_NEAR(residuals[1], 0.2 / (0.1 * (model->param(9).upper - model->param(9).lower)), 1e-12);
}

TEST(CeresModelTest, AnEmptyNodeSubsetIsValid) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams(), {});
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  dag::AddPriorFromModel(&problem, &cache, dag::ParamKind::kLocal, 0.5);
  ceres::Solver::Options options;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  EXPECT_TRUE(summary.IsSolutionUsable());
  EXPECT_TRUE(cache.nodes().empty());
  double position[3];
  EXPECT_FALSE(cache.NodeAt(cache.blocks().data(), 0, position, nullptr));
}

}  // namespace

namespace {

TEST(CeresModelTest, NodePairResidualPassesTheGradientChecker) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  const dag::NodePairResidual cost(&cache, 5, 2,
                                   Eigen::Vector3d(0.1, 0.0, -0.2), 3.0);
  ExpectGradientCheckPasses(cost, cache);
  double residuals[3];
  ASSERT_TRUE(cost.Evaluate(cache.blocks().data(), residuals, nullptr));
  const dag::Evaluation e = model->EvaluateAt(model->DefaultParams(), false);
  EXPECT_NEAR(residuals[2],
              3.0 * (e.positions[3 * 5 + 2] - e.positions[3 * 2 + 2] + 0.2),
              1e-12);
  dag::ModelEvaluationCache subset(*model, model->DefaultParams(), {5});
  EXPECT_THROW(dag::NodePairResidual(&subset, 5, 2), std::invalid_argument);
}

// Calibration over several samples: each sample (known global pose) has a cache
// of its own, all share one static block, one callback forwards to all caches.
TEST(CeresModelTest, SamplesShareAStaticBlock) {
  const dag::GeneratedModel<dag_test_fixtures::FixtureArm> model("arm");
  const double true_length = 2.3;
  double length = 1.0;  // the shared static block (one parameter)
  std::vector<std::unique_ptr<dag::ModelEvaluationCache>> caches;
  dag::EvaluationCallbacks callbacks;
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &callbacks;
  ceres::Problem problem(problem_options);
  for (double angle : {0.1, 0.7, 1.3, 2.0}) {
    caches.push_back(std::make_unique<dag::ModelEvaluationCache>(
        model, std::vector<double>{length, angle, 0.0}));
    dag::ModelEvaluationCache& cache = *caches.back();
    cache.ShareBlock(dag::ParamKind::kStatic, &length);
    EXPECT_EQ(cache.block(dag::ParamKind::kStatic), &length);
    callbacks.Add(&cache);
    cache.AddParameterBlocks(&problem);
    cache.HoldKindConstant(&problem, dag::ParamKind::kGlobal);
    cache.HoldKindConstant(&problem, dag::ParamKind::kLocal);
    const Eigen::Vector3d tip(true_length * std::cos(angle),
                              true_length * std::sin(angle), 0.0);
    problem.AddResidualBlock(new dag::PointResidual3D(&cache, 1, tip), nullptr,
                             cache.blocks());
  }
  EXPECT_EQ(problem.NumParameterBlocks(), 1 + 2 * 4);
  dag::SetBoundsFromModel(&problem, *caches[0]);
  ceres::Solver::Options options;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
  EXPECT_NEAR(length, true_length, 1e-8);
  for (const auto& cache : caches) EXPECT_EQ(cache->Params()[0], length);
  EXPECT_THROW(caches[0]->ShareBlock(dag::ParamKind::kStatic, nullptr),
               std::invalid_argument);
  const dag::GeneratedModel<dag_test_fixtures::FixturePoint> point("point");
  dag::ModelEvaluationCache no_static(point, {0.5});
  EXPECT_THROW(no_static.ShareBlock(dag::ParamKind::kStatic, &length),
               std::invalid_argument);
}

TEST(CeresModelTest, ALevelOfDetailIsEvaluatedThroughEvaluateLod) {
  using dag_test_fixtures::FixtureArm;
  const dag::GeneratedModel<FixtureArm> model("arm");
  dag::ModelEvaluationCache cache(model, {1.5, 0.3, 0.2},
                                  model.lods()[0].nodes);
  const int before = FixtureArm::lod_evaluations;
  double position[3];
  ASSERT_TRUE(cache.NodeAt(cache.blocks().data(), 2, position, nullptr));
  EXPECT_EQ(FixtureArm::lod_evaluations, before + 1);
  EXPECT_DOUBLE_EQ(position[2], 0.2);
  const dag::PointResidual3D cost(&cache, 2, Eigen::Vector3d(1.0, 1.0, 0.0));
  ExpectGradientCheckPasses(cost, cache);
}

}  // namespace

namespace {

TEST(CeresModelTest, SurfacePointResidualsPassTheGradientChecker) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  const dag::SurfacePoint point{{{3, 4, 5}}, {{0.2, 0.5, 0.3}}};
  const dag::ProjectionResidual projection(&cache, point, Camera(),
                                           Eigen::Vector2d(300.0, 200.0));
  ExpectGradientCheckPasses(projection, cache);
  const dag::PointResidual3D point3d(&cache, point, Eigen::Vector3d::Zero());
  ExpectGradientCheckPasses(point3d, cache);
  dag::ModelEvaluationCache subset(*model, model->DefaultParams(), {3, 4});
  EXPECT_THROW(dag::PointResidual3D(&subset, point, Eigen::Vector3d::Zero()),
               std::invalid_argument);
  const dag::SurfacePoint two_nodes{{{3, 4, 5}}, {{0.5, 0.5, 0.0}}};
  EXPECT_NO_THROW(
      dag::PointResidual3D(&subset, two_nodes, Eigen::Vector3d::Zero()));
  const dag::SurfacePoint bad{{{3, 4, 5}}, {{NAN, 0.5, 0.0}}};
  EXPECT_THROW(dag::PointResidual3D(&cache, bad, Eigen::Vector3d::Zero()),
               std::invalid_argument);
}

// Features attached to the surface where they were seen, followed to where they
// are seen next, give back the motion (the tracker's KLT step).
TEST(CeresModelTest, FeaturesOnTheSurfaceRecoverTheMotion) {
  const auto model = AllKinds();
  const dag::PinholeCamera camera = Camera();
  const std::vector<double> before = model->DefaultParams();
  std::vector<double> after = before;
  after[5] += 0.04;  // t[0]
  after[6] -= 0.03;  // t[1]
  const dag::Evaluation e0 = model->EvaluateAt(before, false);
  const dag::Mesh mesh0 = dag::MeshFromPositions(*model, e0.positions.data());
  const dag::Evaluation e1 = model->EvaluateAt(after, false);
  const dag::Mesh mesh1 = dag::MeshFromPositions(*model, e1.positions.data());
  // Pixels over the mesh: the projections of triangle centroids.
  std::vector<Eigen::Vector2d> pixels;
  for (const dag::Triangle& t : mesh0.triangles) {
    Eigen::Vector2d uv;
    const Eigen::Vector3d c =
        (mesh0.vertices[t[0]] + mesh0.vertices[t[1]] + mesh0.vertices[t[2]]) /
        3.0;
    if (camera.Project(c, &uv)) pixels.push_back(uv);
  }
  const auto picked = dag::PickSurfacePoints(camera, mesh0, pixels);

  dag::ModelEvaluationCache cache(*model, before);
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  cache.HoldKindConstant(&problem, dag::ParamKind::kStatic);
  cache.HoldKindConstant(&problem, dag::ParamKind::kLocal);
  cache.HoldParamsConstant(&problem, {1, 2, 3, 4, 7});  // in-plane motion only
  int features = 0;
  for (const auto& point : picked) {
    if (!point) continue;
    Eigen::Vector2d seen;
    ASSERT_TRUE(camera.Project(point->At(mesh1), &seen));
    problem.AddResidualBlock(
        new dag::ProjectionResidual(&cache, *point, camera, seen), nullptr,
        cache.blocks());
    ++features;
  }
  ASSERT_GE(features, 2);
  ceres::Solver::Options options;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
  EXPECT_NEAR(cache.Params()[5], after[5], 1e-7);
  EXPECT_NEAR(cache.Params()[6], after[6], 1e-7);
}

}  // namespace

namespace {

// Fits a and bend of an arm to the points of `truth`, len held constant unless
// `free_shape`; returns the solution. The arm's EvaluatePrepared counts calls.
template <typename Arm>
std::vector<double> SolveArm(const std::vector<double>& truth, bool free_shape,
                             int* preparations = nullptr) {
  const dag::GeneratedModel<Arm> model("arm");
  const dag::Evaluation target = model.EvaluateAt(truth);
  const double len = free_shape ? 1.0 : truth[0];
  dag::ModelEvaluationCache cache(model, {len, 0.1, 0.0});
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  if (!free_shape) cache.HoldKindConstant(&problem, dag::ParamKind::kStatic);
  for (int node = 0; node < model.num_nodes(); ++node) {
    problem.AddResidualBlock(
        new dag::PointResidual3D(
            &cache, node,
            Eigen::Vector3d(target.positions[3 * node],
                            target.positions[3 * node + 1],
                            target.positions[3 * node + 2])),
        nullptr, cache.blocks());
  }
  dag::SetBoundsFromModel(&problem, cache);
  ceres::Solver::Options options;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  EXPECT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
  EXPECT_LT(summary.final_cost, 1e-20) << summary.BriefReport();
  if (preparations != nullptr) *preparations = cache.preparations();
  return cache.Params();
}

// With the static block held constant the cache prepares once and evaluates
// every later point through EvaluatePrepared; the answer is the unstaged one.
TEST(CeresModelTest, TheCachePreparesOnceForAHeldShape) {
  using dag_test_fixtures::FixtureArm;
  using dag_test_fixtures::FixtureStagedArm;
  const std::vector<double> truth = {1.7, 0.8, 0.35};
  const int prepares = FixtureStagedArm::prepare_calls;
  const int evaluations = FixtureStagedArm::evaluate_prepared_calls;
  int preparations = 0;
  const std::vector<double> staged =
      SolveArm<FixtureStagedArm>(truth, false, &preparations);
  EXPECT_EQ(preparations, 1);
  EXPECT_EQ(FixtureStagedArm::prepare_calls, prepares + 1);
  EXPECT_GT(FixtureStagedArm::evaluate_prepared_calls, evaluations + 2);
  EXPECT_EQ(staged, SolveArm<FixtureArm>(truth, false));
  EXPECT_EQ(staged[0], truth[0]);
  EXPECT_NEAR(staged[1], truth[1], 1e-9);
  EXPECT_NEAR(staged[2], truth[2], 1e-9);

  // A free shape: prepared again whenever it moved; still the unstaged answer.
  const std::vector<double> free_staged =
      SolveArm<FixtureStagedArm>(truth, true, &preparations);
  EXPECT_GT(preparations, 1);
  EXPECT_EQ(free_staged, SolveArm<FixtureArm>(truth, true));
  EXPECT_NEAR(free_staged[0], truth[0], 1e-9);
}

TEST(CeresModelTest, StagedModelResidualsPassTheGradientChecker) {
  // The checker moves the static parameter too: the cache must not answer
  // with what it prepared for another shape.
  const dag::GeneratedModel<dag_test_fixtures::FixtureStagedArm> model("arm");
  dag::ModelEvaluationCache cache(model, {1.5, 0.3, 0.2});
  cache.PrepareForEvaluation(true, true);
  EXPECT_EQ(cache.preparations(), 1);
  const dag::PointResidual3D point(&cache, 2, Eigen::Vector3d(1.0, 1.0, 0.0));
  ExpectGradientCheckPasses(point, cache);
  const dag::ProjectionResidual projection(&cache, 1, Camera(),
                                           Eigen::Vector2d(320.0, 240.0));
  ExpectGradientCheckPasses(projection, cache);
}

// The point fit of SolvesPoseAndExpressionFromPoints with `threads` threads,
// with the cache as the problem's evaluation callback or without (then every
// thread evaluates the model itself).
ceres::Solver::Summary SolvePointFit(int threads, bool with_callback,
                                     std::vector<double>* solution) {
  const auto model = AllKinds();
  std::vector<double> truth = model->DefaultParams();
  truth[5] += 0.05;
  truth[7] -= 0.1;
  truth[8] = 0.55;
  truth[9] = -0.15;
  truth[2] += 0.05;
  const dag::Evaluation target = model->EvaluateAt(truth);
  std::vector<double> start = model->DefaultParams();
  start[0] = truth[0];
  dag::ModelEvaluationCache cache(*model, start);
  ceres::Problem::Options problem_options;
  if (with_callback) problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  cache.HoldKindConstant(&problem, dag::ParamKind::kStatic);
  for (int node = 0; node < model->num_nodes(); ++node) {
    if (model->node_names()[node] == "free") continue;
    for (int copy = 0; copy < 8; ++copy) {  // enough blocks for every thread
      problem.AddResidualBlock(
          new dag::PointResidual3D(
              &cache, node,
              Eigen::Vector3d(target.positions[3 * node],
                              target.positions[3 * node + 1],
                              target.positions[3 * node + 2])),
          nullptr, cache.blocks());
    }
  }
  dag::SetBoundsFromModel(&problem, cache);
  ceres::Solver::Options options;
  options.num_threads = threads;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  *solution = cache.Params();
  return summary;
}

TEST(CeresModelTest, SeveralThreadsGiveTheAnswerOfOne) {
  for (bool with_callback : {true, false}) {
    std::vector<double> one, four;
    const ceres::Solver::Summary s1 = SolvePointFit(1, with_callback, &one);
    const ceres::Solver::Summary s4 = SolvePointFit(4, with_callback, &four);
    ASSERT_TRUE(s1.IsSolutionUsable()) << s1.FullReport();
    ASSERT_TRUE(s4.IsSolutionUsable()) << s4.FullReport();
    // Ceres uses at most as many threads as the machine has cores.
    EXPECT_GE(s4.num_threads_used, 2);
    EXPECT_LT(s4.final_cost, 1e-20) << s4.BriefReport();
    ASSERT_EQ(one.size(), four.size());
    // The quaternion q[0..3] (parameters 1-4) is normalised by the model, so
    // its length is free: compare the rotation it stands for.
    const double n1 = std::sqrt(one[1] * one[1] + one[2] * one[2] +
                                one[3] * one[3] + one[4] * one[4]);
    const double n4 = std::sqrt(four[1] * four[1] + four[2] * four[2] +
                                four[3] * four[3] + four[4] * four[4]);
    for (size_t j = 0; j < one.size(); ++j) {
      const bool quaternion = j >= 1 && j <= 4;
      // Ceres sums the gradient thread by thread, in another order than one
      // thread does: the steps differ in their last bits, the solutions (both
      // at a cost under 1e-20) by less than the solver's accuracy.
      EXPECT_NEAR(quaternion ? four[j] / n4 : four[j],
                  quaternion ? one[j] / n1 : one[j], 1e-10)
          << "parameter " << j << (with_callback ? "" : ", no callback");
    }
  }
}

TEST(CeresModelTest, ConcurrentResidualsReadTheOneCachedEvaluation) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams());
  cache.PrepareForEvaluation(true, true);
  const int evaluations = cache.evaluations();
  std::vector<std::unique_ptr<dag::ProjectionResidual>> costs;
  for (int node = 0; node < model->num_nodes(); ++node) {
    costs.push_back(std::make_unique<dag::ProjectionResidual>(
        &cache, node, Camera(), Eigen::Vector2d(300.0, 200.0)));
  }
  // Each thread evaluates every residual with its Jacobian many times.
  auto run = [&](std::vector<double>* out) {
    std::vector<double> block[3];
    double* jacobians[3];
    for (int b = 0; b < 3; ++b) {
      block[b].resize(2 * cache.block_sizes()[b]);
      jacobians[b] = block[b].data();
    }
    for (int round = 0; round < 200; ++round) {
      out->clear();
      for (const auto& cost : costs) {
        double r[2];
        if (!cost->Evaluate(cache.blocks().data(), r, jacobians)) {
          out->push_back(std::nan(""));
          continue;
        }
        out->insert(out->end(), r, r + 2);
        for (int b = 0; b < 3; ++b)
          out->insert(out->end(), block[b].begin(), block[b].end());
      }
    }
  };
  std::vector<double> alone;
  run(&alone);
  std::vector<std::vector<double>> results(4);
  std::vector<std::thread> threads;
  for (auto& result : results) threads.emplace_back(run, &result);
  for (std::thread& t : threads) t.join();
  for (const auto& result : results) EXPECT_EQ(result, alone);
  EXPECT_EQ(cache.evaluations(), evaluations);  // nobody evaluated again
}

TEST(CeresModelTest, ABadSetNodesLeavesTheCacheAsItWas) {
  const auto model = AllKinds();
  dag::ModelEvaluationCache cache(*model, model->DefaultParams(), {1, 3});
  cache.PrepareForEvaluation(true, true);
  const int evaluations = cache.evaluations();
  EXPECT_THROW(cache.SetNodes({2, 99}), std::invalid_argument);
  EXPECT_THROW(cache.SetNodes({4, 0, 4}), std::invalid_argument);
  EXPECT_EQ(cache.nodes(), (std::vector<int>{1, 3}));
  EXPECT_EQ(cache.SlotOfNode(3), 1);
  EXPECT_EQ(cache.SlotOfNode(4), -1);
  EXPECT_EQ(cache.SlotOfNode(2), -1);
  EXPECT_EQ(cache.SlotOfNode(0), -1);
  // The evaluation it held is still held.
  double position[3], jacobian[3 * 10];
  ASSERT_TRUE(cache.NodeAt(cache.blocks().data(), 3, position, jacobian));
  EXPECT_EQ(cache.evaluations(), evaluations);
  const dag::Evaluation e = model->EvaluateAt(model->DefaultParams());
  for (int a = 0; a < 3; ++a) EXPECT_EQ(position[a], e.positions[9 + a]);
  EXPECT_FALSE(cache.NodeAt(cache.blocks().data(), 4, position, nullptr));
  // A good one takes effect.
  cache.SetNodes({4});
  EXPECT_EQ(cache.SlotOfNode(4), 0);
  EXPECT_EQ(cache.SlotOfNode(3), -1);
  ASSERT_TRUE(cache.NodeAt(cache.blocks().data(), 4, position, nullptr));
  for (int a = 0; a < 3; ++a) EXPECT_EQ(position[a], e.positions[12 + a]);
}

}  // namespace
