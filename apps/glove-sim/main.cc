// glove-sim: a simulated CyberGlove on a pseudo-terminal (design/interfaces.md).
//   glove-sim --link PATH [--sensors 18|22] [--truth CALIB.json] [--rate HZ]
//             [--poses POSES.json] [--seed N] [--drop-bytes P] [--garbage P]
//             [--unplug EVERY:FOR] [--disconnect EVERY:FOR]
// Reads "pose NAME" and "quit" lines on stdin.
#include <unistd.h>

#include <csignal>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>

#include "dag/glove/calibration.h"
#include "dag/glove/poses.h"
#include "dag/glove/simulator.h"
#include "dag/registry.h"

namespace {

dag::glove::Simulator* running = nullptr;

void OnSignal(int) {
  if (running != nullptr) running->Stop();
}

int Usage(const std::string& message) {
  if (!message.empty()) std::cerr << "glove-sim: " << message << "\n";
  std::cerr
      << "usage: glove-sim --link PATH [--sensors 18|22] [--truth CALIB.json] "
         "[--rate HZ]\n"
         "                 [--poses POSES.json] [--seed N] [--drop-bytes P] "
         "[--garbage P]\n"
         "                 [--unplug EVERY:FOR] [--disconnect EVERY:FOR]\n"
         "commands on stdin: pose NAME, quit\n";
  return 2;
}

bool Number(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && end == text.c_str() + text.size() &&
         std::isfinite(*value);
}

}  // namespace

int main(int argc, char** argv) {
  dag::glove::SimulatorOptions options;
  int sensors = 22;
  std::string truth_path, poses_path = DAG_GLOVE_POSES;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      Usage("");
      return 0;
    }
    if (i + 1 >= argc) return Usage("unexpected argument '" + arg + "'");
    const std::string value = argv[++i];
    double x = 0.0;
    try {
      if (arg == "--link") {
        options.link = value;
      } else if (arg == "--sensors") {
        if (value != "18" && value != "22") return Usage("--sensors is 18 or 22");
        sensors = std::stoi(value);
      } else if (arg == "--truth") {
        truth_path = value;
      } else if (arg == "--poses") {
        poses_path = value;
      } else if (arg == "--rate") {
        if (!Number(value, &x) || x <= 0.0 || x > 1000.0) {
          return Usage("--rate wants a rate in Hz, 0 < HZ <= 1000");
        }
        options.rate_hz = x;
      } else if (arg == "--seed") {
        if (!Number(value, &x) || x < 0 || x != std::floor(x)) {
          return Usage("--seed wants a whole number");
        }
        options.wearer.seed = static_cast<uint32_t>(x);
        options.faults.seed = static_cast<uint32_t>(x) + 1;
      } else if (arg == "--drop-bytes" || arg == "--garbage") {
        if (!Number(value, &x) || x < 0.0 || x > 1.0) {
          return Usage(arg + " wants a probability, 0..1");
        }
        (arg == "--drop-bytes" ? options.faults.drop_bytes
                               : options.faults.garbage) = x;
      } else if (arg == "--unplug") {
        dag::glove::ParsePeriodicFault(arg, value, &options.faults.unplug_every,
                                       &options.faults.unplug_for);
      } else if (arg == "--disconnect") {
        dag::glove::ParsePeriodicFault(arg, value,
                                       &options.faults.disconnect_every,
                                       &options.faults.disconnect_for);
      } else {
        return Usage("unexpected argument '" + arg + "'");
      }
    } catch (const std::invalid_argument& e) {
      return Usage(e.what());
    }
  }
  if (options.link.empty()) return Usage("--link is required");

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
    dag::glove::Simulator simulator(*hand, dag::glove::ReadPoses(poses_path),
                                    truth, options);
    running = &simulator;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGPIPE, SIG_IGN);
    std::cout << "glove-sim: " << sensors << "-sensor CyberGlove on "
              << options.link << " (" << simulator.slave_path() << ") at "
              << options.rate_hz << " Hz" << std::endl;
    simulator.Run(STDIN_FILENO, std::cout, std::cerr);
    running = nullptr;
  } catch (const std::exception& e) {
    std::cerr << "glove-sim: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
