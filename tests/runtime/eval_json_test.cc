// dagc eval's JSON from C++: number formatting, --set parsing, the layout.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "dag/dag.h"
#include "test_util.h"

namespace {

TEST(FormatDoubleTest, MatchesPythonRepr) {
  EXPECT_EQ(dag::FormatDouble(0.0), "0.0");
  EXPECT_EQ(dag::FormatDouble(-0.0), "-0.0");
  EXPECT_EQ(dag::FormatDouble(1.0), "1.0");
  EXPECT_EQ(dag::FormatDouble(-2.5), "-2.5");
  EXPECT_EQ(dag::FormatDouble(0.1), "0.1");
  EXPECT_EQ(dag::FormatDouble(200.0), "200.0");
  EXPECT_EQ(dag::FormatDouble(0.0001), "0.0001");
  EXPECT_EQ(dag::FormatDouble(1e-5), "1e-05");
  EXPECT_EQ(dag::FormatDouble(-3.837089178740803e-05),
            "-3.837089178740803e-05");
  EXPECT_EQ(dag::FormatDouble(0.1049994058054941), "0.1049994058054941");
  EXPECT_EQ(dag::FormatDouble(1e15), "1000000000000000.0");
  EXPECT_EQ(dag::FormatDouble(1e16), "1e+16");
  EXPECT_EQ(dag::FormatDouble(1.5e300), "1.5e+300");
  EXPECT_EQ(dag::FormatDouble(123456.789), "123456.789");
  EXPECT_EQ(dag::FormatDouble(std::numeric_limits<double>::quiet_NaN()), "NaN");
  EXPECT_EQ(dag::FormatDouble(-HUGE_VAL), "-Infinity");
  // Every printed number reads back as the same double.
  for (double x : {M_PI, 1.0 / 3.0, -2.0 / 7.0 * 1e-9, 6.02214076e23, 5e-324}) {
    EXPECT_EQ(std::strtod(dag::FormatDouble(x).c_str(), nullptr), x);
  }
}

TEST(JsonStringTest, Escapes) {
  EXPECT_EQ(dag::JsonString("c[0]"), "\"c[0]\"");
  EXPECT_EQ(dag::JsonString("a\"b\\c\n"), "\"a\\\"b\\\\c\\n\"");
  EXPECT_EQ(dag::JsonString("\x01"), "\"\\u0001\"");
  EXPECT_EQ(dag::JsonString("\xc3\xa9"), "\"\\u00e9\"");  // é
}

TEST(ParamsFromSettingsTest, SetsByNameAndKeepsDefaults) {
  const auto model = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  const std::vector<double> q =
      dag::ParamsFromSettings(*model, {"q[2]=0.25", "l1=-1e-3"});
  std::vector<double> expected = model->DefaultParams();
  expected[3] = 0.25;
  expected[9] = -1e-3;
  EXPECT_EQ(q, expected);
}

TEST(ParamsFromSettingsTest, RejectsBadSettings) {
  const auto model = dag::LoadIr(dag_test::DataPath("cube_simple.json"));
  for (const char* bad : {"width", "=1", "width=", "width=abc", "width=1x",
                          "width=nan", "width=inf", "size=1"}) {
    EXPECT_THROW(dag::ParamsFromSettings(*model, {bad}), std::invalid_argument)
        << bad;
  }
  try {
    dag::ParamsFromSettings(*model, {"widht=2"});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("width, height, depth"),
              std::string::npos);
  }
}

TEST(EvalJsonTest, LaysOutLikeDagcEval) {
  const auto model = dag::LoadIr(dag_test::DataPath("cube_simple.json"));
  const std::string json = dag::EvalJson(*model, {2.5, 0.5, 1.75});
  EXPECT_EQ(json.substr(0, 50),
            "{\n \"model\": \"cube_simple\",\n \"params\": [\n  \"width\",");
  EXPECT_NE(
      json.find(
          " \"positions\": [\n  [\n   -1.25,\n   -0.25,\n   -0.875\n  ],"),
      std::string::npos);
  EXPECT_EQ(json.substr(json.size() - 4), "]\n}\n");
}

TEST(EvalJsonTest, LodSelectsItsNodes) {
  const auto model = dag::LoadIr(dag_test::DataPath("cube_simple.json"));
  bool finite = false;
  const std::string json =
      dag::EvalJson(*model, model->DefaultParams(), 0, &finite);
  EXPECT_TRUE(finite);
  EXPECT_NE(json.find("\"c[3]\""), std::string::npos);
  EXPECT_EQ(json.find("\"c[4]\""), std::string::npos);
}

}  // namespace
