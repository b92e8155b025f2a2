// The generated struct direct::Bar through dagc::ceres: the angle that puts the tip
// at a target, the static length held constant (prepared once).
#include <ceres/ceres.h>

#include <cmath>
#include <cstdio>

#include "bar.h"
#include "dag/ceres_model.h"
#include "dag/generated_model.h"

int main() {
  const dag::GeneratedModel<direct::Bar> model("bar");
  dag::ModelEvaluationCache cache(model, {2.0, 0.1});
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  cache.HoldKindConstant(&problem, dag::ParamKind::kStatic);
  const Eigen::Vector3d target(2.0 * std::cos(0.7), 2.0 * std::sin(0.7), 0.0);
  problem.AddResidualBlock(
      new dag::PointResidual3D(&cache, model.FindNode("tip"), target), nullptr,
      cache.blocks());
  ceres::Solver::Options options;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const double angle = cache.Params()[1];
  if (!summary.IsSolutionUsable() || std::fabs(angle - 0.7) > 1e-9 ||
      cache.preparations() != 1) {
    std::printf("angle %.17g (expected 0.7), %d preparations\n%s\n", angle,
                cache.preparations(), summary.BriefReport().c_str());
    return 1;
  }
  std::printf("outside_fit: ok\n");
  return 0;
}
