// The generated C++ of every acceptance model (dagc compile, registered through
// DAG_REGISTER_MODEL in the build's acceptance_models.cc) against the expected
// JSON of the acceptance cases and against the interpreted DAG of its IR.
#include <gtest/gtest.h>
#include "test_paths.h"  // DAG_*: paths of the tests' files

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "dag/core.h"
#include "test_util.h"

namespace {

using nlohmann::json;

json ReadJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  return json::parse(in);
}

std::vector<std::string> RegisteredModels() {
  return dag::ModelRegistry::Global().Names();
}

class GeneratedModelTest : public ::testing::TestWithParam<std::string> {};

TEST_P(GeneratedModelTest, AgreesWithTheInterpreter) {
  const std::unique_ptr<dag::Model> generated =
      dag::ModelRegistry::Global().Create(GetParam());
  const std::unique_ptr<dag::Model> interpreted = dag::LoadIr(
      std::string(DAG_ACCEPTANCE_IR_DIR) + "/" + GetParam() + ".json");
  ASSERT_EQ(generated->num_params(), interpreted->num_params());
  ASSERT_EQ(generated->node_names(), interpreted->node_names());
  EXPECT_EQ(generated->triangles(), interpreted->triangles());
  for (int j = 0; j < generated->num_params(); ++j) {
    const dag::ParamInfo& a = generated->param(j);
    const dag::ParamInfo& b = interpreted->param(j);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.kind, b.kind) << a.name;
    EXPECT_EQ(a.default_value, b.default_value) << a.name;
    EXPECT_EQ(a.lower, b.lower) << a.name;
    EXPECT_EQ(a.upper, b.upper) << a.name;
  }
  ASSERT_EQ(generated->landmarks().size(), interpreted->landmarks().size());
  for (size_t l = 0; l < generated->landmarks().size(); ++l) {
    EXPECT_EQ(generated->landmarks()[l].name, interpreted->landmarks()[l].name);
    EXPECT_EQ(generated->landmarks()[l].node, interpreted->landmarks()[l].node);
  }
  ASSERT_EQ(generated->lods().size(), interpreted->lods().size());

  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const int P = generated->num_params();
  const int rows = 3 * generated->num_nodes();
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<double> q = generated->DefaultParams();
    if (trial > 0) {
      for (double& x : q) x += jitter(rng) * std::max(1.0, std::fabs(x));
    }
    const dag::Evaluation a = generated->EvaluateAt(q);
    const dag::Evaluation b = interpreted->EvaluateAt(q);
    for (int r = 0; r < rows; ++r) {
      EXPECT_TRUE(dag_test::Near(a.positions[r], b.positions[r], 1e-12))
          << "row " << r;
      for (int j = 0; j < P; ++j) {
        EXPECT_TRUE(
            dag_test::Near(a.jacobian[r * P + j], b.jacobian[r * P + j], 1e-12))
            << "d row " << r << " / d " << generated->param(j).name;
      }
    }
    // The sparse evaluation fills exactly the dense Jacobian's non-zeros.
    const dag::JacobianPattern& pattern = generated->jacobian_pattern();
    std::vector<double> positions(rows), values(pattern.nonzeros());
    generated->EvaluateSparse(q.data(), positions.data(), values.data());
    std::vector<double> dense(a.jacobian.size(), 0.0);
    for (int r = 0; r < rows; ++r) {
      for (int k = pattern.row_start[r]; k < pattern.row_start[r + 1]; ++k) {
        dense[r * P + pattern.cols[k]] = values[k];
      }
    }
    EXPECT_EQ(positions, a.positions);
    EXPECT_EQ(dense, a.jacobian);
    for (size_t lod = 0; lod < generated->lods().size(); ++lod) {
      const std::vector<int>& nodes = generated->lods()[lod].nodes;
      std::vector<double> lp(3 * nodes.size()), lj(3 * nodes.size() * P);
      generated->EvaluateLod(static_cast<int>(lod), q.data(), lp.data(),
                             lj.data());
      for (size_t k = 0; k < nodes.size(); ++k) {
        for (int axis = 0; axis < 3; ++axis) {
          EXPECT_EQ(lp[3 * k + axis], a.positions[3 * nodes[k] + axis]);
        }
      }
    }
  }
}

TEST_P(GeneratedModelTest, JacobianMatchesFiniteDifferences) {
  const std::unique_ptr<dag::Model> model =
      dag::ModelRegistry::Global().Create(GetParam());
  dag_test::ExpectJacobianMatchesFiniteDifferences(*model,
                                                   model->DefaultParams());
}

// Model::Prepare / EvaluatePrepared* equal Evaluate* for the generated code
// (its own Prepare) and for the interpreter of the same model (the static
// values kept), on random shapes and random poses and expressions.
TEST_P(GeneratedModelTest, StagedEvaluationEqualsEvaluate) {
  const std::unique_ptr<dag::Model> generated =
      dag::ModelRegistry::Global().Create(GetParam());
  const std::unique_ptr<dag::Model> interpreted = dag::LoadIr(
      std::string(DAG_ACCEPTANCE_IR_DIR) + "/" + GetParam() + ".json");
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  auto random_params = [&] {
    std::vector<double> q = generated->DefaultParams();
    for (double& x : q) x += jitter(rng) * std::max(1.0, std::fabs(x));
    return q;
  };
  for (int trial = 0; trial < 3; ++trial) {
    const std::vector<double> shape = random_params();
    const std::vector<double> q = random_params();
    dag_test::ExpectStagedMatchesEvaluate(*generated, shape, q, 0.0);
    dag_test::ExpectStagedMatchesEvaluate(*interpreted, shape, q, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Models, GeneratedModelTest,
                         ::testing::ValuesIn(RegisteredModels()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

TEST(GeneratedAcceptanceTest, EveryCaseGivesTheExpectedJson) {
  const json cases = ReadJson(std::string(DAG_ACCEPTANCE_DIR) + "/cases.json");
  ASSERT_FALSE(cases.empty());
  for (const json& c : cases) {
    std::string model = c["model"].get<std::string>();
    model = model.substr(model.rfind('/') + 1);
    model = model.substr(0, model.size() - 4);
    SCOPED_TRACE(c["expected"].get<std::string>());
    const std::unique_ptr<dag::Model> generated =
        dag::ModelRegistry::Global().Create(model);
    const std::vector<double> q = dag::ParamsFromSettings(
        *generated, c["set"].get<std::vector<std::string>>());
    const json got = json::parse(dag::EvalJson(*generated, q));
    const json expected = ReadJson(std::string(DAG_ACCEPTANCE_DIR) + "/" +
                                   c["expected"].get<std::string>());
    EXPECT_EQ(got["model"], expected["model"]);
    EXPECT_EQ(got["params"], expected["params"]);
    EXPECT_EQ(got["nodes"], expected["nodes"]);
    for (const char* key : {"positions", "jacobian"}) {
      ASSERT_EQ(got[key].size(), expected[key].size());
      for (size_t r = 0; r < got[key].size(); ++r) {
        for (size_t k = 0; k < got[key][r].size(); ++k) {
          EXPECT_TRUE(dag_test::Near(got[key][r][k].get<double>(),
                                     expected[key][r][k].get<double>(), 1e-9))
              << key << "[" << r << "][" << k << "]";
        }
      }
    }
  }
}

}  // namespace
