// The interpreted DAG: hand-written IR files, every dependency kind and scalar
// form against finite differences, malformed IR, degenerate inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dag/dag.h"
#include "test_util.h"

namespace {

TEST(InterpreterTest, CubeMatchesTheClosedForm) {
  const auto model = dag::LoadIr(dag_test::DataPath("cube_simple.json"));
  ASSERT_EQ(model->num_nodes(), 8);
  EXPECT_EQ(model->node_names()[3], "c[3]");
  EXPECT_EQ(model->param(0).kind, dag::ParamKind::kStatic);
  EXPECT_DOUBLE_EQ(model->param(0).lower, 0.01);
  EXPECT_EQ(model->triangles().size(), 12u);
  EXPECT_EQ(model->source(), "cube_simple.dag");
  // Each coordinate depends on one edge length: the pattern is per coordinate.
  EXPECT_EQ(model->jacobian_pattern().nonzeros(), 24);
  const std::vector<double> q = {2.5, 0.5, 1.75};
  const dag::Evaluation e = model->EvaluateAt(q);
  for (int i = 0; i < 8; ++i) {
    const double s[3] = {2.0 * (i % 2) - 1, 2.0 * ((i / 2) % 2) - 1,
                         2.0 * (i / 4) - 1};
    for (int a = 0; a < 3; ++a) {
      EXPECT_DOUBLE_EQ(e.positions[3 * i + a], s[a] * q[a] / 2);
      for (int j = 0; j < 3; ++j) {
        EXPECT_DOUBLE_EQ(e.jacobian[(3 * i + a) * 3 + j],
                         a == j ? s[a] / 2 : 0.0);
      }
    }
  }
}

TEST(InterpreterTest, EveryDependencyAndScalarFormMatchesFiniteDifferences) {
  const auto model = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  ASSERT_EQ(model->num_params(), 10);
  dag_test::ExpectJacobianMatchesFiniteDifferences(*model,
                                                   model->DefaultParams());
  std::vector<double> q = model->DefaultParams();
  for (int j = 0; j < model->num_params(); ++j) q[j] += 0.05 * (j % 3) - 0.03;
  dag_test::ExpectJacobianMatchesFiniteDifferences(*model, q);
}

TEST(InterpreterTest, RotationFollowsRodrigues) {
  // p = (1, 0, 0) rotated about z (axis (0, 0, 2), normalised) through (0, 1,
  // 0) by a.
  const std::string ir = R"({"format": "dagc-ir", "version": 1, "model": "spin",
    "params": [{"name": "a", "kind": "global", "default": 0.0, "lo": null, "hi": null}],
    "scalars": [["param", 0], ["const", 0.0], ["const", 1.0], ["const", 2.0]],
    "nodes": [
      {"name": "p", "normal": false, "dep": {"kind": "fixed", "c": [1, 0, 0]}},
      {"name": "r", "normal": true, "dep": {"kind": "rotate", "p": 0,
        "axis": [1, 1, 3], "angle": 0, "center": [1, 2, 1]}}],
    "outputs": [1], "triangles": [], "landmarks": [], "lods": []})";
  const auto model = dag::InterpretedModel::FromJson(ir, "spin.json");
  for (double a : {0.0, 0.3, M_PI / 2, 2.0}) {
    const dag::Evaluation e = model->EvaluateAt({a});
    EXPECT_NEAR(e.positions[0], std::cos(a) + std::sin(a), 1e-15);
    EXPECT_NEAR(e.positions[1], 1.0 + std::sin(a) - std::cos(a), 1e-15);
    EXPECT_NEAR(e.positions[2], 0.0, 1e-15);
    EXPECT_NEAR(e.jacobian[0], std::cos(a) - std::sin(a), 1e-15);
    EXPECT_NEAR(e.jacobian[1], std::cos(a) + std::sin(a), 1e-15);
  }
}

TEST(InterpreterTest, SubsetsLodsAndSparseAgreeWithTheFullEvaluation) {
  const auto model = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  std::vector<double> q = model->DefaultParams();
  const dag::Evaluation all = model->EvaluateAt(q);
  const int P = model->num_params();
  const std::vector<int> subset = {5, 0, 3};
  std::vector<double> pos(9), jac(9 * P);
  model->EvaluateNodes(subset, q.data(), pos.data(), jac.data());
  for (size_t k = 0; k < subset.size(); ++k) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(pos[3 * k + a], all.positions[3 * subset[k] + a]);
      for (int j = 0; j < P; ++j) {
        EXPECT_EQ(jac[(3 * k + a) * P + j],
                  all.jacobian[(3 * subset[k] + a) * P + j]);
      }
    }
  }
  const int lod = model->FindLod("few");
  ASSERT_GE(lod, 0);
  model->EvaluateLod(lod, q.data(), pos.data(), nullptr);
  EXPECT_EQ(pos[0], all.positions[3 * 6]);
  EXPECT_EQ(pos[3], all.positions[3 * 1]);
  model->EvaluateNodes({}, q.data(), nullptr,
                       nullptr);  // empty subset: nothing to do

  const dag::JacobianPattern& pattern = model->jacobian_pattern();
  ASSERT_EQ(pattern.row_start.size(), 3u * model->num_nodes() + 1);
  std::vector<double> sparse_pos(3 * model->num_nodes()),
      values(pattern.nonzeros());
  model->EvaluateSparse(q.data(), sparse_pos.data(), values.data());
  EXPECT_EQ(sparse_pos, all.positions);
  std::vector<double> dense(all.jacobian.size(), 0.0);
  for (size_t r = 0; r + 1 < pattern.row_start.size(); ++r) {
    for (int k = pattern.row_start[r]; k < pattern.row_start[r + 1]; ++k) {
      dense[r * P + pattern.cols[k]] = values[k];
    }
  }
  EXPECT_EQ(dense, all.jacobian);  // no non-zero outside the pattern
  EXPECT_LT(pattern.nonzeros(),
            3 * model->num_nodes() * P);  // and it is sparse
}

TEST(InterpreterTest, EvaluationWithoutJacobianGivesTheSamePositions) {
  const auto model = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  const std::vector<double> q = model->DefaultParams();
  EXPECT_EQ(model->EvaluateAt(q, false).positions,
            model->EvaluateAt(q, true).positions);
}

// A chain of 100000 layered nodes: deep enough to overflow the stack of a
// naively recursive evaluator.
TEST(InterpreterTest, DeepChainsDoNotRecurse) {
  const int depth = 100000;
  std::ostringstream ir;
  ir << R"({"format": "dagc-ir", "version": 1, "model": "chain",
    "params": [{"name": "s", "kind": "local", "default": 1.0, "lo": null, "hi": null}],
    "scalars": [["param", 0]], "nodes": [
      {"name": "n0", "normal": false, "dep": {"kind": "fixed", "c": [0, 0, 0]}})";
  for (int i = 1; i <= depth; ++i) {
    ir << ",\n{\"name\": \"n" << i
       << "\", \"normal\": " << (i == depth ? "true" : "false")
       << R"(, "dep": {"kind": "add_vector", "terms": [[1.0, )" << i - 1
       << R"(]], "c": [0, 0, 0], "vectors": [[0, [0, 0, 0.001]]]}})";
  }
  ir << "], \"outputs\": [" << depth
     << "], \"triangles\": [], \"landmarks\": [], \"lods\": []}";
  const auto model = dag::InterpretedModel::FromJson(ir.str(), "chain.json");
  const dag::Evaluation e = model->EvaluateAt({2.0});
  EXPECT_NEAR(e.positions[2], depth * 0.002, 1e-6);
  EXPECT_NEAR(e.jacobian[2], depth * 0.001, 1e-6);
}

// A zero rotation axis is a singular input (spec/ir.md): the node's position
// and Jacobian are NaN, as in the generated code; dagc eval reports it.
TEST(InterpreterTest, ZeroRotationAxisIsNotANumber) {
  const std::string ir =
      R"({"format": "dagc-ir", "version": 1, "model": "degenerate",
    "params": [{"name": "a", "kind": "global", "default": 0.5, "lo": null, "hi": null}],
    "scalars": [["param", 0], ["const", 0.0]],
    "nodes": [
      {"name": "p", "normal": false, "dep": {"kind": "fixed", "c": [1, 2, 3]}},
      {"name": "r", "normal": true, "dep": {"kind": "rotate", "p": 0,
        "axis": [1, 1, 1], "angle": 0, "center": [1, 1, 1]}}],
    "outputs": [1]})";
  const auto model = dag::InterpretedModel::FromJson(ir, "degenerate.json");
  const dag::Evaluation e = model->EvaluateAt({0.5});
  for (double x : e.positions) EXPECT_TRUE(std::isnan(x));
  for (double x : e.jacobian) EXPECT_TRUE(std::isnan(x));
}

// A zero pose quaternion normalised by the model divides 0 by 0: the result is
// reported as non-finite (AllFinite), never a crash.
TEST(InterpreterTest, ZeroQuaternionIsReportedNotFinite) {
  const auto model = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  std::vector<double> q = model->DefaultParams();
  for (int j = 1; j <= 4; ++j) q[j] = 0.0;
  const dag::Evaluation e = model->EvaluateAt(q);
  EXPECT_FALSE(
      dag::AllFinite(e.positions.data(), static_cast<int>(e.positions.size())));
  // Nodes before the pose stay finite.
  EXPECT_TRUE(dag::AllFinite(e.positions.data(), 6));
}

struct MalformedCase {
  const char* name;
  const char* edit_from;  // replaced in the valid IR below
  const char* edit_to;
  const char* message;  // expected in the error
};

const char kValidIr[] = R"({"format": "dagc-ir", "version": 1, "model": "m",
  "params": [{"name": "a", "kind": "global", "default": 0.0, "lo": null, "hi": null}],
  "scalars": [["param", 0], ["const", 2.0], ["mul", 0, 1]],
  "nodes": [
    {"name": "o", "normal": false, "dep": {"kind": "fixed", "c": [0, 0, 0]}},
    {"name": "n", "normal": true, "dep": {"kind": "scale", "p": 0, "s": 2, "center": [1, 1, 1]}},
    {"name": "k", "normal": true, "dep": {"kind": "linear", "terms": [[0.5, 1]], "c": [0, 0, 0]}}],
  "outputs": [1, 2], "triangles": [[0, 1, 1]], "landmarks": [{"name": "l", "node": 1}],
  "lods": [{"name": "c", "nodes": [0]}]})";

void PrintTo(const MalformedCase& c, std::ostream* os) { *os << c.name; }

class MalformedIrTest : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(MalformedIrTest, IsAClearError) {
  const MalformedCase& c = GetParam();
  std::string ir = kValidIr;
  const size_t at = ir.find(c.edit_from);
  ASSERT_NE(at, std::string::npos) << c.edit_from;
  ir.replace(at, std::string(c.edit_from).size(), c.edit_to);
  try {
    dag::InterpretedModel::FromJson(ir, "bad.json");
    FAIL() << "no error for " << c.name;
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.json"), std::string::npos) << what;
    EXPECT_NE(what.find(c.message), std::string::npos) << "got: " << what;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Fields, MalformedIrTest,
    ::testing::Values(
        MalformedCase{"format", "dagc-ir", "other", "format"},
        MalformedCase{"version", "\"version\": 1", "\"version\": 7", "version"},
        MalformedCase{"json", "\"outputs\"", "outputs", "not valid JSON"},
        MalformedCase{"kind", "\"global\"", "\"dynamic\"", "params[0].kind"},
        MalformedCase{"default", "\"default\": 0.0", "\"default\": \"x\"",
                      "params[0].default"},
        MalformedCase{"op", "\"mul\"", "\"frob\"", "scalars[2][0]"},
        MalformedCase{"forward", "[\"mul\", 0, 1]", "[\"mul\", 0, 2]",
                      "scalars[2][2]"},
        MalformedCase{"param", "[\"param\", 0]", "[\"param\", 3]",
                      "scalars[0][1]"},
        MalformedCase{"arity", "[\"const\", 2.0]", "[\"const\"]", "scalars[1]"},
        MalformedCase{"dep", "\"scale\"", "\"shear\"", "nodes[1].dep.kind"},
        MalformedCase{"p", "\"p\": 0", "\"p\": 9", "nodes[1].dep.p"},
        MalformedCase{"missing", "\"s\": 2, ", "", "nodes[1].dep.s: missing"},
        MalformedCase{"center", "\"center\": [1, 1, 1]", "\"center\": [1, 1]",
                      "nodes[1].dep.center"},
        MalformedCase{"term", "[[0.5, 1]]", "[[0.5, -1]]",
                      "nodes[2].dep.terms[0][1]"},
        MalformedCase{"cycle", "[[0.5, 1]]", "[[0.5, 2]]", "cycle"},
        MalformedCase{"ghost output", "[1, 2]", "[0, 2]", "outputs[0]"},
        MalformedCase{"missing output", "[1, 2]", "[1]",
                      "missing from outputs"},
        MalformedCase{"triangle", "[[0, 1, 1]]", "[[0, 1, 5]]",
                      "triangles[0][2]"},
        MalformedCase{"landmark", "\"node\": 1}", "\"node\": 2}",
                      "landmarks[0].node"},
        MalformedCase{"lod", "\"nodes\": [0]", "\"nodes\": [0, 4]",
                      "lods[0].nodes[1]"}),
    [](const ::testing::TestParamInfo<MalformedCase>& info) {
      std::string name = info.param.name;
      for (char& ch : name) {
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      }
      return name;
    });

TEST(InterpreterTest, TheValidBaseOfTheMalformedCasesLoads) {
  EXPECT_NO_THROW(dag::InterpretedModel::FromJson(kValidIr, "ok.json"));
}

}  // namespace

namespace {

// No parameters at all (a rigid object): every Jacobian has zero columns.
TEST(InterpreterTest, AModelWithoutParametersEvaluates) {
  const std::string ir =
      R"({"format": "dagc-ir", "version": 1, "model": "rigid",
    "params": [], "scalars": [],
    "nodes": [{"name": "a", "normal": true, "dep": {"kind": "fixed", "c": [1, 2, 3]}},
              {"name": "b", "normal": true, "dep": {"kind": "linear",
                "terms": [[2.0, 0]], "c": [0, 0, 1]}}],
    "outputs": [0, 1], "triangles": [], "landmarks": [], "lods": []})";
  const auto model = dag::InterpretedModel::FromJson(ir, "rigid.json");
  EXPECT_EQ(model->num_params(), 0);
  const dag::Evaluation e = model->EvaluateAt({});
  EXPECT_EQ(e.positions, (std::vector<double>{1, 2, 3, 2, 4, 7}));
  EXPECT_TRUE(e.jacobian.empty());
  EXPECT_EQ(model->jacobian_pattern().nonzeros(), 0);
  std::vector<double> positions(6);
  model->EvaluateSparse(nullptr, positions.data(), nullptr);
  EXPECT_EQ(positions, e.positions);
  EXPECT_EQ(model->EvaluateAt({}, false).positions, e.positions);
}

}  // namespace
