// The Model interface through the generated-model adapter, and the registry.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "dag/dag.h"
#include "fixture_generated_model.h"
#include "test_util.h"

namespace {

using dag_test_fixtures::FixtureArm;
using dag_test_fixtures::FixturePoint;

DAG_REGISTER_MODEL(fixture_arm, dag_test_fixtures::FixtureArm);

TEST(GeneratedModelTest, DescribesTheGeneratedStruct) {
  const dag::GeneratedModel<FixtureArm> model("fixture_arm");
  EXPECT_EQ(model.name(), "fixture_arm");
  ASSERT_EQ(model.num_params(), 3);
  EXPECT_EQ(model.param(0).name, "len");
  EXPECT_EQ(model.param(0).kind, dag::ParamKind::kStatic);
  EXPECT_EQ(model.param(1).kind, dag::ParamKind::kGlobal);
  EXPECT_EQ(model.param(2).kind, dag::ParamKind::kLocal);
  EXPECT_DOUBLE_EQ(model.param(0).lower, 0.1);
  EXPECT_DOUBLE_EQ(model.param(0).upper, 10.0);
  EXPECT_FALSE(model.param(1).has_lower());
  EXPECT_FALSE(model.param(1).has_upper());
  EXPECT_EQ(model.num_nodes(), 3);
  EXPECT_EQ(model.FindNode("lifted"), 2);
  EXPECT_EQ(model.FindNode("nope"), -1);
  ASSERT_EQ(model.triangles().size(), 1u);
  EXPECT_EQ(model.triangles()[0], (dag::Triangle{0, 1, 2}));
  ASSERT_EQ(model.landmarks().size(), 1u);
  EXPECT_EQ(model.landmarks()[0].name, "end");
  EXPECT_EQ(model.FindLandmark("end"), 0);
  ASSERT_EQ(model.lods().size(), 1u);
  EXPECT_EQ(model.lods()[0].nodes, (std::vector<int>{0, 2}));
  EXPECT_EQ(model.ParamsOfKind(dag::ParamKind::kGlobal), (std::vector<int>{1}));
  EXPECT_EQ(model.DefaultParams(), (std::vector<double>{1.0, 0.0, 0.0}));
}

TEST(GeneratedModelTest, MinimalStructGetsDefaults) {
  const dag::GeneratedModel<FixturePoint> model("fixture_point");
  ASSERT_EQ(model.num_params(), 1);
  EXPECT_EQ(model.param(0).kind, dag::ParamKind::kGlobal);
  EXPECT_FALSE(model.param(0).has_lower());
  EXPECT_TRUE(model.triangles().empty());
  EXPECT_TRUE(model.landmarks().empty());
  EXPECT_TRUE(model.lods().empty());
  EXPECT_THROW(
      model.EvaluateLod(0, model.DefaultParams().data(), nullptr, nullptr),
      std::out_of_range);
  const dag::Evaluation e = model.EvaluateAt({2.0});
  EXPECT_EQ(e.positions, (std::vector<double>{2.0, 0.0, 0.0}));
}

TEST(GeneratedModelTest, EvaluatesPositionsAndJacobian) {
  const dag::GeneratedModel<FixtureArm> model("fixture_arm");
  const std::vector<double> q = {2.0, 0.5, 0.25};
  const dag::Evaluation e = model.EvaluateAt(q);
  EXPECT_NEAR(e.positions[3], 2.0 * std::cos(0.5), 1e-15);
  EXPECT_NEAR(e.positions[8], 0.25, 1e-15);
  dag_test::ExpectJacobianMatchesFiniteDifferences(model, q);
}

TEST(GeneratedModelTest, SubsetsAndLodsMatchTheFullEvaluation) {
  const dag::GeneratedModel<FixtureArm> model("fixture_arm");
  const std::vector<double> q = {2.0, 0.5, 0.25};
  const dag::Evaluation all = model.EvaluateAt(q);
  std::vector<double> pos(6), jac(18);
  model.EvaluateLod(0, q.data(), pos.data(), jac.data());
  model.EvaluateNodes({2, 1}, q.data(), pos.data(), jac.data());
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(pos[a], all.positions[6 + a]);
    EXPECT_EQ(pos[3 + a], all.positions[3 + a]);
    for (int j = 0; j < 3; ++j)
      EXPECT_EQ(jac[a * 3 + j], all.jacobian[(6 + a) * 3 + j]);
  }
  model.EvaluateLod(0, q.data(), pos.data(), jac.data());
  EXPECT_EQ(pos[3 + 2], all.positions[8]);
  // An empty subset is valid and writes nothing.
  model.EvaluateNodes({}, q.data(), nullptr, nullptr);
  EXPECT_THROW(model.EvaluateNodes({3}, q.data(), pos.data(), nullptr),
               std::out_of_range);
  EXPECT_THROW(model.EvaluateNodes({-1}, q.data(), pos.data(), nullptr),
               std::out_of_range);
  EXPECT_THROW(model.EvaluateLod(1, q.data(), pos.data(), nullptr),
               std::out_of_range);
}

TEST(GeneratedModelTest, SparseValuesFollowThePattern) {
  const dag::GeneratedModel<FixtureArm> model("fixture_arm");
  const std::vector<double> q = {2.0, 0.5, 0.25};
  const dag::Evaluation all = model.EvaluateAt(q);
  const dag::JacobianPattern& pattern = model.jacobian_pattern();
  ASSERT_EQ(pattern.row_start.size(), 10u);
  std::vector<double> pos(9), values(pattern.nonzeros());
  model.EvaluateSparse(q.data(), pos.data(), values.data());
  std::vector<double> dense(27, 0.0);
  for (int r = 0; r < 9; ++r) {
    for (int k = pattern.row_start[r]; k < pattern.row_start[r + 1]; ++k) {
      dense[r * 3 + pattern.cols[k]] = values[k];
    }
  }
  EXPECT_EQ(dense, all.jacobian);
}

TEST(StagedEvaluationTest, AGeneratedModelRunsItsOwnPrepare) {
  using dag_test_fixtures::FixtureStagedArm;
  const dag::GeneratedModel<FixtureStagedArm> model("staged_arm");
  const int prepares = FixtureStagedArm::prepare_calls;
  const int evaluations = FixtureStagedArm::evaluate_prepared_calls;
  dag_test::ExpectStagedMatchesEvaluate(model, {2.5, -1.0, 3.0},
                                        {0.7, 0.4, 0.9}, 0.0);
  EXPECT_EQ(FixtureStagedArm::prepare_calls, prepares + 1);
  // EvaluatePrepared and EvaluatePreparedNodes, with and without a Jacobian;
  // the lod goes through EvaluateLod.
  EXPECT_EQ(FixtureStagedArm::evaluate_prepared_calls, evaluations + 4);
}

TEST(StagedEvaluationTest, OtherModelsKeepTheStaticValues) {
  const dag::GeneratedModel<FixtureArm> arm("fixture_arm");
  dag_test::ExpectStagedMatchesEvaluate(arm, {2.5, -1.0, 3.0}, {0.7, 0.4, 0.9},
                                        0.0);
  const dag::GeneratedModel<FixturePoint> point("fixture_point");  // no static
  dag_test::ExpectStagedMatchesEvaluate(point, {1.0}, {-2.0}, 0.0);
  const auto interpreted = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  std::vector<double> shape = interpreted->DefaultParams();
  shape[0] = 1.25;
  std::vector<double> q = interpreted->DefaultParams();
  q[8] = 0.3;
  q[5] = -0.2;
  dag_test::ExpectStagedMatchesEvaluate(*interpreted, shape, q, 0.0);
  std::unique_ptr<dag::PreparedState> state = interpreted->NewPreparedState();
  interpreted->Prepare(shape.data(), state.get());
  EXPECT_EQ(state->static_values(), std::vector<double>{1.25});
}

TEST(StagedEvaluationTest, MisusedStatesAreErrors) {
  using dag_test_fixtures::FixtureStagedArm;
  const dag::GeneratedModel<FixtureStagedArm> model("staged_arm");
  const dag::GeneratedModel<FixtureStagedArm> other("other_arm");
  const std::vector<double> q = model.DefaultParams();
  double positions[9];
  std::unique_ptr<dag::PreparedState> state = model.NewPreparedState();
  EXPECT_THROW(model.EvaluatePrepared(*state, q.data(), positions, nullptr),
               std::invalid_argument);  // not prepared
  EXPECT_THROW(other.Prepare(q.data(), state.get()), std::invalid_argument);
  EXPECT_THROW(model.Prepare(q.data(), nullptr), std::invalid_argument);
  model.Prepare(q.data(), state.get());
  EXPECT_THROW(other.EvaluatePrepared(*state, q.data(), positions, nullptr),
               std::invalid_argument);
  EXPECT_THROW(
      other.EvaluatePreparedNodes(*state, {0}, q.data(), positions, nullptr),
      std::invalid_argument);
  EXPECT_THROW(
      other.EvaluatePreparedLod(*state, 0, q.data(), positions, nullptr),
      std::invalid_argument);
  EXPECT_THROW(
      model.EvaluatePreparedNodes(*state, {3}, q.data(), positions, nullptr),
      std::out_of_range);
  EXPECT_THROW(
      model.EvaluatePreparedLod(*state, 1, q.data(), positions, nullptr),
      std::out_of_range);
}

TEST(ModelRegistryTest, CreatesRegisteredModelsByName) {
  const std::vector<std::string> names = dag::ModelRegistry::Global().Names();
  EXPECT_NE(std::find(names.begin(), names.end(), "fixture_arm"), names.end());
  const std::unique_ptr<dag::Model> model = dag::LoadModel("fixture_arm");
  EXPECT_EQ(model->name(), "fixture_arm");
  EXPECT_EQ(model->num_nodes(), 3);
}

TEST(ModelRegistryTest, UnknownNamesAndDuplicatesAreClearErrors) {
  try {
    dag::LoadModel("no_such_model");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("fixture_arm"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(dag::RegisterGeneratedModel<FixtureArm>("fixture_arm"),
               std::invalid_argument);
  dag::ModelRegistry local;
  EXPECT_THROW(local.Register("", [] { return nullptr; }),
               std::invalid_argument);
  EXPECT_FALSE(local.Contains("fixture_arm"));
}

TEST(ModelRegistryTest, JsonPathsLoadTheInterpreter) {
  const std::unique_ptr<dag::Model> model =
      dag::LoadModel(dag_test::DataPath("cube_simple.json"));
  EXPECT_EQ(model->name(), "cube_simple");
  EXPECT_NE(dynamic_cast<dag::InterpretedModel*>(model.get()), nullptr);
  EXPECT_THROW(dag::LoadModel("/nonexistent/model.json"), std::runtime_error);
}

TEST(ModelTest, ParamKindNames) {
  EXPECT_STREQ(dag::ParamKindName(dag::ParamKind::kLocal), "local");
  EXPECT_EQ(dag::ParseParamKind("static"), dag::ParamKind::kStatic);
  EXPECT_THROW(dag::ParseParamKind("dynamic"), std::invalid_argument);
}

}  // namespace
