// dag::CommandLine (the glove programs' dag::glove::CommandLine): options,
// --help, --version, and the messages and exit statuses of mistakes; and the
// check of a serial port before a program waits on it.
#include "dag/glove/command_line.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>


namespace {

constexpr char kUsage[] = "prog --port PATH [--rate HZ]";

struct Outcome {
  std::optional<int> stop;
  std::string out;
  std::string err;
};

// Parses `args` (after the program's name) with a line of every kind of option.
Outcome Parse(std::vector<const char*> args, std::string* port, double* rate,
              int* baud, int* samples) {
  dag::glove::CommandLine cli("prog", kUsage, "Does things.");
  cli.Text("--port", port).Help("PATH", "the port");
  cli.Number("--rate", "wants a rate, 1..100", 1.0, 100.0, rate).Help("HZ", "the rate");
  cli.Choice("--baud", {115200, 9600}, baud).Help("", "the speed");
  cli.Whole("--samples", "wants 1 or more", 1, 1000, samples).Alias("-n").Help("N", "how many");
  cli.Option("--fault", "", [](const std::string& text) -> bool {
    throw std::invalid_argument("--fault wants EVERY:FOR, not '" + text + "'");
  });
  args.insert(args.begin(), "prog");
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  Outcome run;
  run.stop = cli.Parse(static_cast<int>(args.size()), args.data());
  run.err = testing::internal::GetCapturedStderr();
  run.out = testing::internal::GetCapturedStdout();
  return run;
}

TEST(CommandLineTest, TakesEveryOption) {
  std::string port;
  double rate = 0;
  int baud = 0, samples = 0;
  const Outcome run = Parse(
      {"--port", "/dev/x", "--rate=2.5", "--baud", "9600", "-n", "7"},
      &port, &rate, &baud, &samples);
  EXPECT_FALSE(run.stop.has_value());
  EXPECT_EQ(run.err, "");
  EXPECT_EQ(port, "/dev/x");
  EXPECT_EQ(rate, 2.5);
  EXPECT_EQ(baud, 9600);
  EXPECT_EQ(samples, 7);
}

TEST(CommandLineTest, HelpDescribesEveryOptionOnStandardOutput) {
  std::string port;
  double rate = 0;
  int baud = 0, samples = 0;
  for (const char* help : {"--help", "-h"}) {
    const Outcome run =
        Parse({"--port", "p", help}, &port, &rate, &baud, &samples);
    ASSERT_TRUE(run.stop.has_value()) << help;
    EXPECT_EQ(*run.stop, 0);
    EXPECT_EQ(run.err, "");
    EXPECT_EQ(run.out,
              "usage: prog --port PATH [--rate HZ]\n"
              "\n"
              "Does things.\n"
              "\n"
              "options:\n"
              "  --port PATH               the port\n"
              "  --rate HZ                 the rate\n"
              "  --baud 115200|9600        the speed\n"
              "  -n, --samples N           how many\n"
              "  --fault VALUE             \n"
              "  -h, --help                print this help and exit\n"
              "  --version                 print the version and exit\n");
  }
}

TEST(CommandLineTest, VersionIsTheProjectsOnStandardOutput) {
  std::string port;
  double rate = 0;
  int baud = 0, samples = 0;
  const Outcome run = Parse({"--version"}, &port, &rate, &baud, &samples);
  ASSERT_TRUE(run.stop.has_value());
  EXPECT_EQ(*run.stop, 0);
  EXPECT_EQ(run.out, std::string("prog ") + dag::Version() + "\n");
  EXPECT_NE(std::string(dag::Version()), "unknown");
}

TEST(CommandLineTest, MistakesAreOneLineAndExitTwo) {
  std::string port;
  double rate = 0;
  int baud = 0, samples = 0;
  const std::vector<std::pair<std::vector<const char*>, std::string>> cases = {
      {{"--nope", "1"}, "prog: unknown option '--nope'"},
      {{"stray"}, "prog: unexpected argument 'stray'"},
      {{"--port"}, "prog: --port needs a value"},
      {{"--port=p", "--samples"}, "prog: --samples needs a value"},
      {{"--port", ""}, "prog: --port wants a value, not an empty one"},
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
    // "prog: error: WHAT (prog --help shows the usage)", one line.
    const std::string what = message.substr(std::string("prog: ").size());
    EXPECT_EQ(run.err, "prog: error: " + what + " (prog --help shows the usage)\n");
    EXPECT_EQ(run.out, "");
  }
  // Nothing was taken from a refused value.
  EXPECT_EQ(rate, 0);
  EXPECT_EQ(baud, 0);
  EXPECT_EQ(samples, 0);
}

TEST(CommandLineTest, UsageRefuseAndFailNameTheProgram) {
  dag::glove::CommandLine cli("prog", kUsage);
  testing::internal::CaptureStderr();
  EXPECT_EQ(cli.Usage("--port is required"), 2);
  EXPECT_EQ(cli.Refuse("--set x=1: no parameter 'x'"), 2);
  EXPECT_EQ(cli.Fail("cannot write c.json: no directory /x"), 1);
  EXPECT_EQ(testing::internal::GetCapturedStderr(),
            "prog: error: --port is required (prog --help shows the usage)\n"
            "prog: error: --set x=1: no parameter 'x'\n"
            "prog: error: cannot write c.json: no directory /x\n");
}

// What glove-calibrate and glove-view say of a --port that is no serial port,
// at once (they used to abort on an ordinary file, and wait 30 s on a missing
// one).
TEST(SerialPortProblemTest, SaysWhatThePortIs) {
  const std::string dir = testing::TempDir();
  const std::string file = dir + "/port_is_a_file";
  std::ofstream(file) << "not a port";
  EXPECT_EQ(dag::glove::SerialPortProblem(file), "a regular file, not a serial port");
  EXPECT_EQ(dag::glove::SerialPortProblem(dir), "a directory, not a serial port");
  EXPECT_EQ(dag::glove::SerialPortProblem("/dev/null"),
            "not a serial port (Inappropriate ioctl for device)");
  EXPECT_EQ(dag::glove::SerialPortProblem(dir + "/no_such_port").rfind("no such file", 0), 0u);
  const std::string fifo = dir + "/port_is_a_fifo";
  std::remove(fifo.c_str());
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(dag::glove::SerialPortProblem(fifo), "not a serial port (not a character device)");
  // A pseudo-terminal is a terminal: what glove-sim offers.
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(grantpt(master), 0);
  ASSERT_EQ(unlockpt(master), 0);
  EXPECT_EQ(dag::glove::SerialPortProblem(ptsname(master)), "");
  close(master);
}

}  // namespace
