// dag::glove::CommandLine: the glove programs' options, --help, and the
// messages and exit statuses of their mistakes.
#include "dag/glove/command_line.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace {

constexpr char kUsage[] = "usage: prog --port PATH [--rate HZ]\n";

struct Outcome {
  std::optional<int> stop;
  std::string err;
};

// Parses `args` (after the program's name) with a line of every kind of option.
Outcome Parse(std::vector<const char*> args, std::string* port, double* rate,
              int* baud, int* samples) {
  dag::glove::CommandLine cli("prog", kUsage);
  cli.Text("--port", port);
  cli.Number("--rate", "wants a rate, 1..100", 1.0, 100.0, rate);
  cli.Choice("--baud", {115200, 9600}, baud);
  cli.Whole("--samples", "wants 1 or more", 1, 1000, samples);
  cli.Option("--fault", "", [](const std::string& text) -> bool {
    throw std::invalid_argument("--fault wants EVERY:FOR, not '" + text + "'");
  });
  args.insert(args.begin(), "prog");
  testing::internal::CaptureStderr();
  Outcome run;
  run.stop = cli.Parse(static_cast<int>(args.size()), args.data());
  run.err = testing::internal::GetCapturedStderr();
  return run;
}

TEST(CommandLineTest, TakesEveryOption) {
  std::string port;
  double rate = 0;
  int baud = 0, samples = 0;
  const Outcome run = Parse(
      {"--port", "/dev/x", "--rate", "2.5", "--baud", "9600", "--samples", "7"},
      &port, &rate, &baud, &samples);
  EXPECT_FALSE(run.stop.has_value());
  EXPECT_EQ(run.err, "");
  EXPECT_EQ(port, "/dev/x");
  EXPECT_EQ(rate, 2.5);
  EXPECT_EQ(baud, 9600);
  EXPECT_EQ(samples, 7);
}

TEST(CommandLineTest, HelpIsTheUsageAndExitZero) {
  std::string port;
  double rate = 0;
  int baud = 0, samples = 0;
  for (const char* help : {"--help", "-h"}) {
    const Outcome run =
        Parse({"--port", "p", help}, &port, &rate, &baud, &samples);
    ASSERT_TRUE(run.stop.has_value()) << help;
    EXPECT_EQ(*run.stop, 0);
    EXPECT_EQ(run.err, kUsage);
  }
}

TEST(CommandLineTest, MistakesAreOneLineThenTheUsageAndExitTwo) {
  std::string port;
  double rate = 0;
  int baud = 0, samples = 0;
  const std::vector<std::pair<std::vector<const char*>, std::string>> cases = {
      {{"--nope", "1"}, "prog: unexpected argument '--nope'"},
      {{"stray"}, "prog: unexpected argument 'stray'"},
      {{"--port"}, "prog: unexpected argument '--port'"},
      {{"--rate", "0x10"}, "prog: --rate wants a rate, 1..100"},
      {{"--rate", " 5"}, "prog: --rate wants a rate, 1..100"},
      {{"--rate", "nan"}, "prog: --rate wants a rate, 1..100"},
      {{"--rate", "inf"}, "prog: --rate wants a rate, 1..100"},
      {{"--rate", "101"}, "prog: --rate wants a rate, 1..100"},
      {{"--baud", "9601"}, "prog: --baud is 115200 or 9600"},
      {{"--baud", " 9600"}, "prog: --baud is 115200 or 9600"},
      {{"--samples", "2.5"}, "prog: --samples wants 1 or more"},
      {{"--samples", "0"}, "prog: --samples wants 1 or more"},
      {{"--samples", "0x5"}, "prog: --samples wants 1 or more"},
      {{"--fault", "1"}, "prog: --fault wants EVERY:FOR, not '1'"},
  };
  for (const auto& [args, message] : cases) {
    const Outcome run = Parse(args, &port, &rate, &baud, &samples);
    ASSERT_TRUE(run.stop.has_value()) << message;
    EXPECT_EQ(*run.stop, 2) << message;
    EXPECT_EQ(run.err, message + "\n" + kUsage);
  }
  // Nothing was taken from a refused value.
  EXPECT_EQ(rate, 0);
  EXPECT_EQ(baud, 0);
  EXPECT_EQ(samples, 0);
}

TEST(CommandLineTest, UsageNamesTheProgram) {
  dag::glove::CommandLine cli("prog", kUsage);
  testing::internal::CaptureStderr();
  EXPECT_EQ(cli.Usage("--port is required"), 2);
  EXPECT_EQ(testing::internal::GetCapturedStderr(),
            std::string("prog: --port is required\n") + kUsage);
}

}  // namespace
