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

}  // namespace

int main(int argc, char** argv) {
  dag::glove::SimulatorOptions options;
  int sensors = 22;
  std::string truth_path, poses_path;
  long long seed = -1;
  dag::glove::CommandLine cli(
      "glove-sim",
      "glove-sim --link PATH [--sensors 18|22] [--truth CALIB.json] [--rate HZ]\n"
      "                 [--poses POSES.json] [--seed N] [--drop-bytes P] [--garbage P]\n"
      "                 [--unplug EVERY:FOR] [--disconnect EVERY:FOR] [--speed K]\n"
      "                 [--extra-bytes N] [--sent SENT.log]",
      "A simulated CyberGlove on a pseudo-terminal whose slave is linked at PATH, for\n"
      "glove-calibrate and glove-view (spec/glove.md). Commands on standard input:\n"
      "pose NAME (the wearer takes a pose of the protocol), quit.");
  cli.Text("--link", &options.link).Help("PATH", "the symlink to the pseudo-terminal (removed on exit)");
  cli.Choice("--sensors", {18, 22}, &sensors).Help("", "the glove's sensors (default 22)");
  cli.Text("--truth", &truth_path).Help("CALIB.json", "the glove's true calibration (default the model's)");
  cli.Text("--poses", &poses_path).Help("POSES.json", "the poses the wearer takes (default the bundled protocol)");
  cli.Option("--rate", "wants a rate in Hz, 0 < HZ <= 1000",
             [&](const std::string& value) {
               double hz = 0.0;
               if (!dag::ParseFiniteNumber(value, &hz) || hz <= 0.0 ||
                   hz > 1000.0) {
                 return false;
               }
               options.rate_hz = hz;
               return true;
             })
      .Help("HZ", "samples per second while streaming (default the unit's 100)");
  cli.Number("--speed", "wants a factor, 0.01..1000", 0.01, 1000.0,
             &options.speed)
      .Help("K", "the unit's clock runs K times real time (rate, faults, motion; for tests)");
  cli.Whole("--extra-bytes", "wants a whole number of bytes, 0..4", 0,
            dag::glove::kMaxExtraBytes, &options.extra_bytes)
      .Help("N", "N bytes after the status byte, as some units send (0..4)");
  cli.Text("--sent", &options.sent_log).Help("SENT.log", "every record the unit sends, one line each");
  cli.Whole("--seed", "wants a whole number", 0, UINT32_MAX, &seed)
      .Help("N", "the wearer's and the faults' random seed");
  cli.Number("--drop-bytes", "wants a probability, 0..1", 0.0, 1.0,
             &options.faults.drop_bytes)
      .Help("P", "each byte sent is lost with probability P");
  cli.Number("--garbage", "wants a probability, 0..1", 0.0, 1.0,
             &options.faults.garbage)
      .Help("P", "a garbage byte is sent before a record with probability P");
  cli.Option("--unplug", "", [&](const std::string& value) {
    dag::glove::ParsePeriodicFault("--unplug", value,
                                   &options.faults.unplug_every,
                                   &options.faults.unplug_for);
    return true;
  }).Help("EVERY:FOR", "the glove is unplugged from the unit for FOR s every EVERY s");
  cli.Option("--disconnect", "", [&](const std::string& value) {
    dag::glove::ParsePeriodicFault("--disconnect", value,
                                   &options.faults.disconnect_every,
                                   &options.faults.disconnect_for);
    return true;
  }).Help("EVERY:FOR", "the serial line is gone for FOR s every EVERY s");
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
      return cli.Fail(truth_path + " is the calibration of a " +
                      std::to_string(truth.sensors) + "-sensor glove, not " +
                      std::to_string(sensors));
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
    return cli.Fail(e.what());
  }
  return dag::kExitOk;
}
