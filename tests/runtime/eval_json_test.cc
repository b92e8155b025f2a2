// dagc eval's JSON from C++: number formatting, --set parsing, the layout.
#include <gtest/gtest.h>

#include <algorithm>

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
  for (const char* bad : {"width=1e400", "width=0x10", "width=-1", "size=1"}) {
    EXPECT_THROW(dag::ParamsFromSettings(*model, {bad}), dag::UsageError)
        << bad;
  }
  // The messages are dagc's (tests/dagc/test_settings.py compares the two).
  auto message = [&](const std::string& setting) {
    try {
      dag::ParamsFromSettings(*model, {setting});
    } catch (const dag::UsageError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("widht=2"),
            "--set widht=2: the model has no parameter 'widht'; did you mean "
            "'width'?");
  EXPECT_EQ(message("zzzzzz=2"),
            "--set zzzzzz=2: the model has no parameter 'zzzzzz' (its "
            "parameters: width, height, depth)");
  EXPECT_EQ(message("width=nan"),
            "--set width=nan: 'nan' is not a finite number");
}

TEST(ParamsFromSettingsTest, AWholeArrayAtOnce) {
  const auto model = dag::LoadIr(dag_test::DataPath("all_kinds.json"));
  const std::vector<double> q =
      dag::ParamsFromSettings(*model, {"q=0.5", "q[1]=2"});
  std::vector<double> expected = model->DefaultParams();
  int elements = 0;
  for (int i = 0; i < model->num_params(); ++i) {
    if (model->param(i).name.rfind("q[", 0) == 0) {
      expected[i] = model->param(i).name == "q[1]" ? 2.0 : 0.5;
      ++elements;
    }
  }
  EXPECT_EQ(elements, 4);
  EXPECT_EQ(q, expected);
}

TEST(ClosestTest, NearNamesOnly) {
  EXPECT_EQ(dag::internal::EditDistance("widht", "width"), 1);
  EXPECT_EQ(dag::internal::EditDistance("kitten", "sitting"), 3);
  EXPECT_EQ(dag::internal::Closest("gian", {"gain", "raw"}), "gain");
  EXPECT_EQ(dag::internal::Closest("abcdef", {"uvwxyz"}), "");
}

TEST(LodFromOptionTest, FindsOrSaysWhatThereIs) {
  const auto model = dag::LoadIr(dag_test::DataPath("cube_simple.json"));
  EXPECT_EQ(dag::LodFromOption(*model, "front"), 0);
  EXPECT_THROW(dag::LodFromOption(*model, "frnt"), dag::UsageError);
}

TEST(EvalJsonTest, LaysOutLikeDagcEval) {
  const auto model = dag::LoadIr(dag_test::DataPath("cube_simple.json"));
  const std::string json = dag::EvalJson(*model, {2.5, 0.5, 1.75});
  // Compact, as Python's json.dumps(obj): one line.
  EXPECT_EQ(json.rfind("{\"model\": \"cube_simple\", \"params\": [\"width\", \"height\", ", 0),
            0u);
  EXPECT_NE(json.find("\"positions\": [[-1.25, -0.25, -0.875], ["),
            std::string::npos);
  EXPECT_EQ(json.substr(json.size() - 4), "]]}\n");
  EXPECT_EQ(std::count(json.begin(), json.end(), '\n'), 1);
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
