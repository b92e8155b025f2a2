// Every acceptance case (../shared/acceptance/cases.json) through the
// interpreted DAG: the IR that `dagc ir` wrote for the case's model (by the
// fixture tests runtime.acceptance.ir.*) must give the expected positions and
// Jacobian to 1e-9, the Jacobian must match central differences, and dag-eval
// must print the same.
#include <gtest/gtest.h>
#include "test_paths.h"  // DAG_*: paths of the tests' files

#include <array>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dag/core.h"
#include "test_util.h"

namespace {

using nlohmann::json;

struct AcceptanceCase {
  std::string model;  // stem of the .dag file
  std::vector<std::string> settings;
  std::string expected;  // path relative to the acceptance directory
};

void PrintTo(const AcceptanceCase& c, std::ostream* os) { *os << c.expected; }

json ReadJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  return json::parse(in);
}

std::vector<AcceptanceCase> Cases() {
  std::vector<AcceptanceCase> cases;
  for (const json& c :
       ReadJson(std::string(DAG_ACCEPTANCE_DIR) + "/cases.json")) {
    AcceptanceCase a;
    std::string model = c["model"].get<std::string>();
    model = model.substr(model.rfind('/') + 1);
    a.model = model.substr(0, model.size() - 4);  // without .dag
    a.settings = c["set"].get<std::vector<std::string>>();
    a.expected = c["expected"].get<std::string>();
    cases.push_back(a);
  }
  return cases;
}

std::string IrPath(const AcceptanceCase& c) {
  return std::string(DAG_ACCEPTANCE_IR_DIR) + "/" + c.model + ".json";
}

void ExpectMatchesExpected(const json& got, const json& expected,
                           const std::string& who) {
  EXPECT_EQ(got["model"], expected["model"]) << who;
  EXPECT_EQ(got["params"], expected["params"]) << who;
  EXPECT_EQ(got["nodes"], expected["nodes"]) << who;
  for (const char* key : {"q", "positions", "jacobian"}) {
    const json flat_got = key[0] == 'q' ? json::array({got[key]}) : got[key];
    const json flat_expected =
        key[0] == 'q' ? json::array({expected[key]}) : expected[key];
    ASSERT_EQ(flat_got.size(), flat_expected.size()) << who << " " << key;
    for (size_t r = 0; r < flat_got.size(); ++r) {
      ASSERT_EQ(flat_got[r].size(), flat_expected[r].size())
          << who << " " << key << "[" << r << "]";
      for (size_t k = 0; k < flat_got[r].size(); ++k) {
        const double a = flat_got[r][k].get<double>();
        const double b = flat_expected[r][k].get<double>();
        EXPECT_TRUE(dag_test::Near(a, b, 1e-9))
            << who << " " << key << "[" << r << "][" << k << "]: " << a
            << " vs " << b;
      }
    }
  }
}

class AcceptanceTest : public ::testing::TestWithParam<AcceptanceCase> {};

TEST_P(AcceptanceTest, InterpreterGivesTheExpectedPositionsAndJacobian) {
  const AcceptanceCase& c = GetParam();
  const std::unique_ptr<dag::Model> model = dag::LoadModel(IrPath(c));
  const std::vector<double> q = dag::ParamsFromSettings(*model, c.settings);
  bool finite = false;
  const json got = json::parse(dag::EvalJson(*model, q, -1, &finite));
  EXPECT_TRUE(finite);
  ExpectMatchesExpected(
      got, ReadJson(std::string(DAG_ACCEPTANCE_DIR) + "/" + c.expected),
      "interpreter");
}

TEST_P(AcceptanceTest, JacobianMatchesFiniteDifferences) {
  const AcceptanceCase& c = GetParam();
  const std::unique_ptr<dag::Model> model = dag::LoadModel(IrPath(c));
  dag_test::ExpectJacobianMatchesFiniteDifferences(
      *model, dag::ParamsFromSettings(*model, c.settings), 1e-6);
}

TEST_P(AcceptanceTest, DagEvalPrintsTheExpectedJson) {
  const AcceptanceCase& c = GetParam();
  std::string command =
      std::string(DAG_EVAL_BINARY) + " --model '" + IrPath(c) + "'";
  for (const std::string& s : c.settings) command += " --set '" + s + "'";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"),
                                             pclose);
  ASSERT_NE(pipe, nullptr) << command;
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0)
    out.append(buf.data(), n);
  const int status = pclose(pipe.release());
  ASSERT_EQ(status, 0) << command;
  ExpectMatchesExpected(
      json::parse(out),
      ReadJson(std::string(DAG_ACCEPTANCE_DIR) + "/" + c.expected), "dag-eval");
}

INSTANTIATE_TEST_SUITE_P(
    Cases, AcceptanceTest, ::testing::ValuesIn(Cases()),
    [](const ::testing::TestParamInfo<AcceptanceCase>& info) {
      std::string name = info.param.expected;
      name = name.substr(name.rfind('/') + 1);
      name = name.substr(0, name.size() - 5);
      for (char& ch : name) {
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      }
      return name;
    });

}  // namespace
