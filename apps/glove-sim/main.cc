// glove-sim: a simulated CyberGlove on a pseudo-terminal (design/interfaces.md).
//   glove-sim --link PATH [--sensors 18|22] [--truth CALIB.json] [--rate HZ]
//             [--poses POSES.json] [--seed N] [--drop-bytes P] [--garbage P]
//             [--unplug EVERY:FOR] [--disconnect EVERY:FOR] [--speed K]
//             [--extra-bytes N] [--sent SENT.log]
// Reads "pose NAME" and "quit" lines on stdin.
#include <unistd.h>

#include <csignal>
#include <cstdint>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "dag/glove/calibration.h"
#include "dag/glove/command_line.h"
#include "dag/glove/poses.h"
#include "dag/glove/simulator.h"
#include "dag/registry.h"

namespace {

dag::glove::Simulator* running = nullptr;

void OnSignal(int) {
  if (running != nullptr) running->Stop();
}

constexpr char kUsage[] =
    "usage: glove-sim --link PATH [--sensors 18|22] [--truth CALIB.json] "
    "[--rate HZ]\n"
    "                 [--poses POSES.json] [--seed N] [--drop-bytes P] "
    "[--garbage P]\n"
    "                 [--unplug EVERY:FOR] [--disconnect EVERY:FOR] "
    "[--speed K]\n"
    "                 [--extra-bytes N] [--sent SENT.log]\n"
    "commands on stdin: pose NAME, quit\n"
    "--extra-bytes N: N bytes after the status byte, as some units send (0..4)\n"
    "--sent SENT.log: every record the unit sends, one line each\n"
    "--speed K: the unit's clock runs K times as fast as real time (rate, faults\n"
    "and the wearer's motion in the unit's seconds; for tests)\n";

}  // namespace

int main(int argc, char** argv) {
  dag::glove::SimulatorOptions options;
  int sensors = 22;
  std::string truth_path, poses_path;
  long long seed = -1;
  dag::glove::CommandLine cli("glove-sim", kUsage);
  cli.Text("--link", &options.link);
  cli.Choice("--sensors", {18, 22}, &sensors);
  cli.Text("--truth", &truth_path);
  cli.Text("--poses", &poses_path);
  cli.Option("--rate", "wants a rate in Hz, 0 < HZ <= 1000",
             [&](const std::string& value) {
               double hz = 0.0;
               if (!dag::ParseFiniteNumber(value, &hz) || hz <= 0.0 ||
                   hz > 1000.0) {
                 return false;
               }
               options.rate_hz = hz;
               return true;
             });
  cli.Number("--speed", "wants a factor, 0.01..1000", 0.01, 1000.0,
             &options.speed);
  cli.Whole("--extra-bytes", "wants a whole number of bytes, 0..4", 0,
            dag::glove::kMaxExtraBytes, &options.extra_bytes);
  cli.Text("--sent", &options.sent_log);
  cli.Whole("--seed", "wants a whole number", 0, UINT32_MAX, &seed);
  cli.Number("--drop-bytes", "wants a probability, 0..1", 0.0, 1.0,
             &options.faults.drop_bytes);
  cli.Number("--garbage", "wants a probability, 0..1", 0.0, 1.0,
             &options.faults.garbage);
  cli.Option("--unplug", "", [&](const std::string& value) {
    dag::glove::ParsePeriodicFault("--unplug", value,
                                   &options.faults.unplug_every,
                                   &options.faults.unplug_for);
    return true;
  });
  cli.Option("--disconnect", "", [&](const std::string& value) {
    dag::glove::ParsePeriodicFault("--disconnect", value,
                                   &options.faults.disconnect_every,
                                   &options.faults.disconnect_for);
    return true;
  });
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  if (seed >= 0) {
    options.wearer.seed = static_cast<uint32_t>(seed);
    options.faults.seed = static_cast<uint32_t>(seed) + 1;
  }
  if (options.link.empty()) return cli.Usage("--link is required");

  try {
    const std::unique_ptr<dag::Model> hand = dag::LoadModel("hand");
    const dag::glove::HandParams params(*hand);
    dag::glove::Calibration truth =
        truth_path.empty()
            ? params.DefaultCalibration(hand->DefaultParams(), sensors)
            : dag::glove::ReadCalibration(truth_path);
    if (truth.sensors != sensors) {
      std::cerr << "glove-sim: " << truth_path << " is the calibration of a "
                << truth.sensors << "-sensor glove, not " << sensors << "\n";
      return 2;
    }
    dag::glove::Simulator simulator(
        *hand,
        dag::glove::ReadPoses(poses_path.empty() ? dag::glove::BundledPosesPath()
                                                 : poses_path),
        truth, options);
    running = &simulator;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGPIPE, SIG_IGN);
    std::cout << "glove-sim: " << sensors << "-sensor CyberGlove on "
              << options.link << " (" << simulator.slave_path() << ") at "
              << options.rate_hz << " Hz";
    if (options.speed != 1.0) std::cout << ", " << options.speed << "x real time";
    std::cout << std::endl;
    simulator.Run(STDIN_FILENO, std::cout, std::cerr);
    running = nullptr;
  } catch (const std::exception& e) {
    std::cerr << "glove-sim: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
