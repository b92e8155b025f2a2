// Test driver for the runtime's interpreted DAG (tests/backend/test_kinds.py): reads an IR
// file and parameter vectors, prints each vector's positions and Jacobian, NaN included
// (dag-eval refuses to print a result that is not finite: it would not be JSON).
//   interp_driver MODEL.json < "count\nq...\n"
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "dag/core.h"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  std::ifstream in(argv[1]);
  std::stringstream text;
  text << in.rdbuf();
  const auto model = dag::InterpretedModel::FromJson(text.str(), argv[1]);
  int count = 0;
  if (std::scanf("%d", &count) != 1) return 2;
  for (int c = 0; c < count; ++c) {
    std::vector<double> q(model->num_params());
    for (double& x : q) {
      if (std::scanf("%lf", &x) != 1) return 2;
    }
    const dag::Evaluation e = model->EvaluateAt(q);
    std::printf("P");
    for (double x : e.positions) std::printf(" %.17g", x);
    std::printf("\nJ");
    for (double x : e.jacobian) std::printf(" %.17g", x);
    std::printf("\n");
  }
  return 0;
}
