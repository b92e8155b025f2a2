// glove-calibrate: the calibration protocol with a CyberGlove, then one Ceres
// solve for the hand model's calibration (design/interfaces.md).
//   glove-calibrate --port PATH [--baud 115200] [--poses POSES.json]
//                   --output CALIB.json [--record RAW.log] [--initial CALIB.json]
//                   [--samples N] [--settle SECONDS]
// Before each pose it prints "POSE <name>: <instruction>" and waits for a line
// on stdin; then it records the pose's samples.
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dag/glove/calibrate.h"
#include "dag/glove/calibration.h"
#include "dag/glove/command_line.h"
#include "dag/glove/poses.h"
#include "dag/glove/stream.h"
#include "dag/registry.h"

namespace {

constexpr char kUsage[] =
    "usage: glove-calibrate --port PATH [--baud 115200] [--poses POSES.json]\n"
    "                       --output CALIB.json [--record RAW.log] "
    "[--initial CALIB.json]\n"
    "                       [--samples N] [--settle SECONDS]\n";

}  // namespace

int main(int argc, char** argv) {
  std::string port, output, record, initial_path, poses_path;
  dag::glove::GloveStream::Options stream_options;
  int samples_per_pose = 200;
  double settle = 0.5;
  dag::glove::CommandLine cli("glove-calibrate", kUsage);
  cli.Text("--port", &port);
  cli.Text("--output", &output);
  cli.Text("--record", &record);
  cli.Text("--poses", &poses_path);
  cli.Text("--initial", &initial_path);
  cli.Choice("--baud", dag::glove::kBaudRates, &stream_options.glove.baud);
  cli.Whole("--samples", "wants a whole number of samples per pose, at least 10", 10,
            100000, &samples_per_pose);
  cli.Number("--settle", "wants seconds, 0..60", 0.0, 60.0, &settle);
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  if (port.empty()) return cli.Usage("--port is required");
  if (output.empty()) return cli.Usage("--output is required");

  try {
    const std::vector<dag::glove::Pose> poses = dag::glove::ReadPoses(
        poses_path.empty() ? dag::glove::BundledPosesPath() : poses_path);
    const std::unique_ptr<dag::Model> hand = dag::LoadModel("hand");
    const dag::glove::HandParams params(*hand);
    dag::glove::RecordLog log(record);
    auto report = [](const std::string& event) {
      std::cerr << "glove-calibrate: " << event << std::endl;
    };
    dag::glove::GloveStream stream(port, stream_options, report, &log);
    stream.Start();
    const int sensors = stream.sensors();
    dag::glove::Calibration initial =
        initial_path.empty() ? params.DefaultCalibration(hand->DefaultParams(), sensors)
                             : dag::glove::ReadCalibration(initial_path);
    if (initial.sensors != sensors) {
      std::cerr << "glove-calibrate: " << initial_path << " is for a " << initial.sensors
                << "-sensor glove; the glove on " << port << " has " << sensors << "\n";
      return 2;
    }
    std::cout << "glove-calibrate: " << sensors << "-sensor CyberGlove on " << port
              << ", " << poses.size() << " poses of " << samples_per_pose
              << " samples" << std::endl;

    std::vector<dag::glove::PoseSamples> samples;
    {
      dag::glove::SampleReader reader(&stream, &log);
      for (const dag::glove::Pose& pose : poses) {
        std::cout << "POSE " << pose.name << ": " << pose.instruction << std::endl;
        std::string line;
        if (!std::getline(std::cin, line)) {
          std::cerr << "glove-calibrate: the input ended before pose " << pose.name
                    << "; nothing written\n";
          return 1;
        }
        const double start = dag::glove::HostSeconds() + settle;
        reader.set_label(pose.name);
        const double allowed = 30.0 + 2.0 * samples_per_pose / stream_options.rate_hz;
        std::vector<dag::glove::Sample> got =
            reader.Collect(samples_per_pose, start, allowed);
        reader.set_label("-");
        if (static_cast<int>(got.size()) < samples_per_pose) {
          std::cerr << "glove-calibrate: only " << got.size() << " of "
                    << samples_per_pose << " samples of pose " << pose.name << " in "
                    << allowed << " s; nothing written\n";
          return 1;
        }
        dag::glove::PoseSamples s;
        s.pose = &pose;
        for (dag::glove::Sample& sample : got) s.records.push_back(std::move(sample.raw));
        samples.push_back(std::move(s));
        std::cout << "  " << pose.name << ": " << got.size() << " samples" << std::endl;
      }
    }
    stream.Stop();
    std::cout << "glove-calibrate: " << stream.samples() << " samples read, "
              << stream.bad_records() << " garbled records dropped, "
              << stream.unplugged_records() << " while the glove was unplugged, "
              << stream.reconnects() << " reconnects" << std::endl;

    const dag::glove::CalibrationResult result =
        dag::glove::Calibrate(*hand, samples, initial, dag::glove::CalibrateOptions());
    std::cout << "calibration: " << result.iterations << " iterations, "
              << (result.converged ? "converged" : "NOT converged") << ", "
              << std::fixed << std::setprecision(2) << result.seconds << " s ("
              << result.solver_report << ")\n";
    std::cout << "  pose            samples  dropped   residual before   after\n";
    for (const dag::glove::PoseFit& fit : result.poses) {
      const char* unit = fit.contact ? "mm " : "deg";
      std::cout << "  " << std::left << std::setw(16) << fit.name << std::right
                << std::setw(7) << fit.samples << std::setw(9) << fit.dropped
                << std::setw(14) << std::setprecision(2) << fit.rms_before << " "
                << unit << std::setw(8) << fit.rms_after << " " << unit << "\n";
    }
    std::cout << "held (not fitted):";
    for (int p : result.held) std::cout << " " << hand->param(p).name;
    std::cout << "\n";
    dag::glove::WriteCalibration(result.calibration, output);
    std::cout << "wrote " << output << std::endl;
    if (!result.converged) {
      std::cerr << "glove-calibrate: the solve did not converge: " << result.solver_report
                << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "glove-calibrate: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
