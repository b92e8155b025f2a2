// glove-view: the hand model driven live by a CyberGlove (design/interfaces.md).
//   glove-view --port PATH --calibration CALIB.json [--snapshot OUT.png]
//              [--samples N] [--save CALIB.json] [--baud 115200]
//              [--adjust SENSOR:GAIN:OFFSET ...]
// In a window, trackbars adjust each sensor's calibration by hand (pick the sensor,
// then its gain and offset; dag/glove/trackbars.h); 's' writes the adjusted
// calibration (--save, default the --calibration file), 'q' or Esc quits.
// --snapshot draws N samples (100) without a window, writes the last picture and
// prints the time per sample. --adjust sets the bars before either (the gain in
// percent of the loaded one, the offset in counts from it); with --snapshot,
// --save writes the adjusted calibration.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dag/glove/calibration.h"
#include "dag/glove/command_line.h"
#include "dag/glove/stream.h"
#include "dag/glove/trackbars.h"
#include "dag/glove/view.h"
#include "dag/output_file.h"
#include "dag/registry.h"

namespace {

double Seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Mean and largest of a list of durations, in milliseconds.
void Report(const char* what, const std::vector<double>& seconds) {
  double sum = 0.0, most = 0.0;
  for (double s : seconds) {
    sum += s;
    most = std::max(most, s);
  }
  std::printf("  %-26s mean %7.3f ms   max %7.3f ms\n", what,
              1000.0 * sum / std::max<size_t>(1, seconds.size()), 1000.0 * most);
}

}  // namespace

int main(int argc, char** argv) {
  std::string port, calibration_path, snapshot, save;
  dag::glove::GloveStream::Options stream_options;
  int samples = 100;
  dag::glove::CommandLine cli(
      "glove-view",
      "glove-view --port PATH --calibration CALIB.json [--snapshot OUT.png]\n"
      "                  [--samples N] [--save CALIB.json] [--baud 115200]\n"
      "                  [--adjust SENSOR:GAIN:OFFSET ...]",
      "The hand model driven live by a CyberGlove, in a window with trackbars that\n"
      "adjust a sensor's calibration ('s' saves, 'q' or Esc quits), or drawn without\n"
      "a window (--snapshot) with the time per sample (spec/glove.md).");
  cli.Text("--port", &port).Help("PATH", "the glove's serial port (or glove-sim's --link)");
  cli.Text("--calibration", &calibration_path).Help("CALIB.json", "the glove's calibration");
  cli.Text("--snapshot", &snapshot).Help("OUT.png", "no window: draw --samples samples, write the last picture");
  cli.Text("--save", &save).Help("CALIB.json", "where 's' (or a snapshot with --adjust) writes the calibration");
  cli.Whole("--samples", "wants 1 or more", 1, 1000000, &samples)
      .Help("N", "samples drawn by --snapshot (default 100)");
  cli.Choice("--baud", dag::glove::kBaudRates, &stream_options.glove.baud)
      .Help("", "the serial line's speed (default 115200)");
  // Each setting is checked here (a usage error) and applied once the
  // calibration is read.
  std::vector<std::string> adjustments;
  cli.Option("--adjust", "", [&](const std::string& value) {
    try {
      dag::glove::CalibrationTrackbars(dag::glove::Calibration()).Apply(value);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("--adjust ") + e.what());
    }
    adjustments.push_back(value);
    return true;
  }).Help("SENSOR:GAIN:OFFSET", "sets the bars first: gain % of the loaded one, offset in counts (repeatable)");
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  if (port.empty()) return cli.Usage("--port is required");
  if (calibration_path.empty()) return cli.Usage("--calibration is required");
  // In the window 's' writes to the --calibration file unless --save says
  // otherwise; a snapshot writes only to a --save given.
  if (save.empty() && snapshot.empty()) save = calibration_path;
  if (snapshot.empty() && std::getenv("DISPLAY") == nullptr &&
      std::getenv("WAYLAND_DISPLAY") == nullptr) {
    return cli.Refuse("no display for a window (DISPLAY is not set); use --snapshot OUT.png");
  }
  if (!snapshot.empty() && (dag::Extension(snapshot).empty() ||
                            !cv::haveImageWriter("x" + dag::Extension(snapshot)))) {
    return cli.Usage("--snapshot " + snapshot +
                     ": no image format has this extension (.png, .jpg, .bmp, .tif, ...)");
  }
  const std::string same = dag::SameOutputs({{"--snapshot", snapshot}, {"--save", save}});
  if (!same.empty()) return cli.Usage(same);

  try {
    // The outputs and the port are checked before the glove is started.
    std::unique_ptr<dag::OutputFile> snapshot_file;
    if (!snapshot.empty()) snapshot_file = std::make_unique<dag::OutputFile>(snapshot);
    if (!save.empty()) dag::CheckOutputFile(save);
    const std::unique_ptr<dag::Model> hand = dag::LoadModel("hand");
    const dag::glove::Calibration loaded = dag::glove::ReadCalibration(calibration_path);
    if (const std::string problem = dag::glove::SerialPortProblem(port); !problem.empty()) {
      return cli.Fail("--port " + port + ": " + problem);
    }
    auto report = [](const std::string& event) {
      std::cerr << "glove-view: " << event << std::endl;
    };
    dag::glove::GloveStream stream(port, stream_options, report, nullptr);
    stream.Start();
    if (stream.sensors() != loaded.sensors) {
      return cli.Fail(calibration_path + " is for a " + std::to_string(loaded.sensors) +
                      "-sensor glove; the glove on " + port + " has " +
                      std::to_string(stream.sensors()));
    }
    dag::glove::ViewOptions view_options;
    view_options.title = "glove-view: " + port;
    dag::glove::CalibrationTrackbars bars(loaded);
    for (const std::string& setting : adjustments) bars.Apply(setting);
    dag::glove::HandView view(*hand, bars.Adjusted(), view_options);
    if (!adjustments.empty()) {
      view.set_selected_sensor(bars.sensor());
      view.set_caption(bars.Caption());
    }

    if (!snapshot.empty()) {
      // Every sample through evaluate and draw, timed: does it keep up with the
      // glove's rate?
      std::vector<double> evaluate, draw, total;
      dag::glove::Sample sample;
      const double start = Seconds();
      for (int n = 0; n < samples; ++n) {
        if (!stream.Next(&sample)) break;
        const double t0 = Seconds();
        view.SetRecord(sample.raw);
        const double t1 = Seconds();
        view.Draw();
        const double t2 = Seconds();
        evaluate.push_back(t1 - t0);
        draw.push_back(t2 - t1);
        total.push_back(t2 - t0);
      }
      const double elapsed = Seconds() - start;
      stream.Stop();
      std::vector<uchar> picture;
      if (!cv::imencode(dag::Extension(snapshot), view.Draw(), picture)) {
        return cli.Fail("cannot encode the picture as " + dag::Extension(snapshot));
      }
      snapshot_file->Write(
          std::string_view(reinterpret_cast<const char*>(picture.data()), picture.size()));
      snapshot_file->Commit();
      std::printf("glove-view: %zu samples in %.2f s (%.1f per second from the glove)\n",
                  total.size(), elapsed, total.size() / std::max(elapsed, 1e-9));
      const std::string evaluate_what =
          "evaluate (model, " + std::to_string(hand->num_nodes()) + " nodes)";
      Report(evaluate_what.c_str(), evaluate);
      Report("draw (render + panel)", draw);
      Report("per sample", total);
      std::printf("wrote %s\n", snapshot.c_str());
      if (!adjustments.empty()) {
        std::printf("adjusted %s\n", bars.Caption().c_str());
        for (const std::string& line : view.PanelLines()) {
          std::printf("  %s\n", line.c_str());
        }
      }
      if (!save.empty()) {
        dag::glove::WriteCalibration(bars.Adjusted(), save);
        std::printf("wrote %s\n", save.c_str());
      }
      return 0;
    }

    // The window, with the latest sample drawn as often as the screen allows.
    dag::glove::SampleReader reader(&stream, nullptr);
    const char* window = "glove-view";
    const char* bars_window = "glove-view calibration";
    cv::namedWindow(window, cv::WINDOW_AUTOSIZE);
    cv::namedWindow(bars_window, cv::WINDOW_NORMAL);
    using Bars = dag::glove::CalibrationTrackbars;
    cv::createTrackbar("sensor", bars_window, nullptr, Bars::kSensorMax);
    cv::createTrackbar("gain %", bars_window, nullptr, Bars::kGainMax);
    cv::createTrackbar("offset +-50", bars_window, nullptr, Bars::kOffsetMax);
    cv::setTrackbarMin("gain %", bars_window, Bars::kGainMin);
    auto show = [&] {  // the gain and offset bars at the sensor's settings
      cv::setTrackbarPos("gain %", bars_window, bars.gain_position());
      cv::setTrackbarPos("offset +-50", bars_window, bars.offset_position());
    };
    cv::setTrackbarPos("sensor", bars_window, bars.sensor());
    show();
    dag::glove::Sample sample;
    while (true) {
      if (bars.Read(cv::getTrackbarPos("sensor", bars_window),
                    cv::getTrackbarPos("gain %", bars_window),
                    cv::getTrackbarPos("offset +-50", bars_window))) {
        show();
      }
      const dag::glove::Calibration adjusted = bars.Adjusted();
      view.set_calibration(adjusted);
      view.set_selected_sensor(bars.sensor());
      view.set_caption(bars.Caption());
      if (reader.Latest(&sample)) view.SetRecord(sample.raw);
      cv::imshow(window, view.Draw());
      const int key = cv::waitKey(10);
      if (key == 'q' || key == 27) break;
      if (key == 's') {
        dag::glove::WriteCalibration(adjusted, save);
        std::cout << "glove-view: wrote " << save << std::endl;
      }
    }
  } catch (const std::exception& e) {
    return cli.Fail(e.what());
  }
  return dag::kExitOk;
}
