// The registered model "bar" through dagc::core: its tip against the closed form.
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "dag/core.h"

int main() {
  const std::unique_ptr<dag::Model> model = dag::LoadModel("bar");
  const std::vector<double> q = {3.0, 0.5};  // len, angle
  const dag::Evaluation e = model->EvaluateAt(q);
  const int tip = model->FindNode("tip");
  const double want[3] = {3.0 * std::cos(0.5), 3.0 * std::sin(0.5), 0.0};
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(e.positions[3 * tip + a] - want[a]) > 1e-12) {
      std::printf("tip[%d] = %.17g, expected %.17g\n", a, e.positions[3 * tip + a],
                  want[a]);
      return 1;
    }
  }
  std::printf("outside_eval: ok\n");
  return 0;
}
