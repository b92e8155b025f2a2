// glove-calibrate: the calibration protocol with a CyberGlove, then one Ceres
// solve for the hand model's calibration (design/interfaces.md).
//   glove-calibrate --port PATH [--baud 115200] [--poses POSES.json]
//                   -o CALIB.json [--record RAW.log] [--initial CALIB.json]
//                   [--samples N] [--settle SECONDS]
// Before each pose it prints "POSE <name>: <instruction>" and waits for a line
// on stdin; then it records the pose's samples.
#include <glog/logging.h>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "dag/glove/calibrate.h"
#include "dag/glove/calibration.h"
#include "dag/glove/command_line.h"
#include "dag/glove/poses.h"
#include "dag/glove/stream.h"
#include "dag/output_file.h"
#include "dag/registry.h"

namespace {

// Every number of the calibration finite, and every pose's residual after.
bool Finite(const dag::glove::CalibrationResult& result) {
  const dag::glove::Calibration& c = result.calibration;
  for (double x : c.gain) if (!std::isfinite(x)) return false;
  for (double x : c.offset) if (!std::isfinite(x)) return false;
  for (double x : c.cross) if (!std::isfinite(x)) return false;
  if (!std::isfinite(c.dip_coupling)) return false;
  for (const dag::glove::PoseFit& fit : result.poses) {
    if (!std::isfinite(fit.rms_after)) return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string port, output, record, initial_path, poses_path;
  dag::glove::GloveStream::Options stream_options;
  int samples_per_pose = 200;
  double settle = 0.5;
  dag::glove::CommandLine cli(
      "glove-calibrate",
      "glove-calibrate --port PATH -o CALIB.json [--baud 115200] [--poses POSES.json]\n"
      "                       [--record RAW.log] [--initial CALIB.json] [--samples N] "
      "[--settle SECONDS]",
      "The calibration protocol with a CyberGlove: before each pose it prints\n"
      "\"POSE <name>: <instruction>\" and waits for a line on standard input, then "
      "records\nthe pose; then one Ceres solve for the hand model's calibration "
      "(spec/glove.md).");
  cli.Text("--port", &port).Help("PATH", "the glove's serial port (or glove-sim's --link)");
  cli.Text("--output", &output).Alias("-o").Help("CALIB.json", "the calibration, written only when the solve converged");
  cli.Text("--record", &record).Help("RAW.log", "every sample and event as it comes");
  cli.Text("--poses", &poses_path).Help("POSES.json", "the protocol (default the bundled calibration_poses.json)");
  cli.Text("--initial", &initial_path).Help("CALIB.json", "the calibration the solve starts from (default the model's)");
  cli.Choice("--baud", dag::glove::kBaudRates, &stream_options.glove.baud)
      .Help("", "the serial line's speed (default 115200)");
  cli.Whole("--samples", "wants a whole number of samples per pose, at least 10", 10,
            100000, &samples_per_pose)
      .Help("N", "samples recorded per pose (default 200)");
  cli.Number("--settle", "wants seconds, 0..60", 0.0, 60.0, &settle)
      .Help("SECONDS", "time to settle into a pose before its samples count (default 0.5)");
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  // Ceres's own log lines ("Terminating: Residual and Jacobian evaluation
  // failed.") are not this program's messages: it reports the solve itself.
  google::InitGoogleLogging(argv[0]);
  FLAGS_minloglevel = google::GLOG_FATAL;
  if (port.empty()) return cli.Usage("--port is required");
  if (output.empty()) return cli.Usage("--output is required");
  const std::string same = dag::SameOutputs({{"--output", output}, {"--record", record}});
  if (!same.empty()) return cli.Usage(same);

  try {
    // The outputs and the port are checked before the protocol starts.
    dag::CheckOutputFile(output);
    const std::vector<dag::glove::Pose> poses = dag::glove::ReadPoses(
        poses_path.empty() ? dag::glove::BundledPosesPath() : poses_path);
    const std::unique_ptr<dag::Model> hand = dag::LoadModel("hand");
    const dag::glove::HandParams params(*hand);
    if (const std::string problem = dag::glove::SerialPortProblem(port); !problem.empty()) {
      return cli.Fail("--port " + port + ": " + problem);
    }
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
      return cli.Fail(initial_path + " is for a " + std::to_string(initial.sensors) +
                      "-sensor glove; the glove on " + port + " has " + std::to_string(sensors));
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
          return cli.Fail("the input ended before pose " + pose.name + "; nothing written");
        }
        const double start = dag::glove::HostSeconds() + settle;
        reader.set_label(pose.name);
        const double allowed = 30.0 + 2.0 * samples_per_pose / stream_options.rate_hz;
        std::vector<dag::glove::Sample> got =
            reader.Collect(samples_per_pose, start, allowed);
        reader.set_label("-");
        if (static_cast<int>(got.size()) < samples_per_pose) {
          std::ostringstream what;
          what << "only " << got.size() << " of " << samples_per_pose << " samples of pose "
               << pose.name << " in " << allowed << " s; nothing written";
          return cli.Fail(what.str());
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
    // A solve that failed or stopped short is no calibration: the old file
    // (or none) stays.
    if (!result.converged || !Finite(result)) {
      return cli.Fail(std::string(Finite(result) ? "the solve did not converge"
                                                 : "the solve failed (not finite)") +
                      ": " + result.solver_report + "; nothing written");
    }
    dag::glove::WriteCalibration(result.calibration, output);
    std::cout << "wrote " << output << std::endl;
  } catch (const std::exception& e) {
    return cli.Fail(e.what());
  }
  return dag::kExitOk;
}
