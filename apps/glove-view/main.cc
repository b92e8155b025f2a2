// glove-view: the hand model driven live by a CyberGlove (design/interfaces.md).
//   glove-view --port PATH --calibration CALIB.json [--snapshot OUT.png]
//              [--samples N] [--save CALIB.json] [--baud 115200]
// In a window, trackbars adjust each sensor's calibration by hand (pick the sensor,
// then its gain and offset); 's' writes the adjusted calibration (--save, default
// the --calibration file), 'q' or Esc quits. --snapshot draws N samples (100)
// without a window, writes the last picture and prints the time per sample.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "dag/glove/calibration.h"
#include "dag/glove/stream.h"
#include "dag/glove/view.h"
#include "dag/registry.h"

namespace {

int Usage(const std::string& message) {
  if (!message.empty()) std::cerr << "glove-view: " << message << "\n";
  std::cerr << "usage: glove-view --port PATH --calibration CALIB.json [--snapshot OUT.png]\n"
               "                  [--samples N] [--save CALIB.json] [--baud 115200]\n";
  return 2;
}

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

// The trackbars: which sensor, its gain (percent of the loaded one) and offset
// (counts from the loaded one).
struct Trackbars {
  int sensor = 4;
  int gain_percent = 100;  // 50..150
  int offset_shift = 50;   // 0..100: -50..+50 counts
  int shown_sensor = -1;
};

}  // namespace

int main(int argc, char** argv) {
  std::string port, calibration_path, snapshot, save;
  dag::glove::GloveStream::Options stream_options;
  int samples = 100;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      Usage("");
      return 0;
    }
    if (i + 1 >= argc) return Usage("unexpected argument '" + arg + "'");
    const std::string value = argv[++i];
    if (arg == "--port") {
      port = value;
    } else if (arg == "--calibration") {
      calibration_path = value;
    } else if (arg == "--snapshot") {
      snapshot = value;
    } else if (arg == "--save") {
      save = value;
    } else if (arg == "--samples") {
      char* end = nullptr;
      const long n = std::strtol(value.c_str(), &end, 10);
      if (*end != '\0' || n < 1 || n > 1000000) return Usage("--samples wants 1 or more");
      samples = static_cast<int>(n);
    } else if (arg == "--baud") {
      if (value != "115200" && value != "57600" && value != "38400" && value != "19200" &&
          value != "9600") {
        return Usage("--baud is 115200, 57600, 38400, 19200 or 9600");
      }
      stream_options.glove.baud = std::stoi(value);
    } else {
      return Usage("unexpected argument '" + arg + "'");
    }
  }
  if (port.empty()) return Usage("--port is required");
  if (calibration_path.empty()) return Usage("--calibration is required");
  if (save.empty()) save = calibration_path;
  if (snapshot.empty() && std::getenv("DISPLAY") == nullptr &&
      std::getenv("WAYLAND_DISPLAY") == nullptr) {
    std::cerr << "glove-view: no display for a window (DISPLAY is not set); use "
                 "--snapshot OUT.png\n";
    return 2;
  }

  try {
    const std::unique_ptr<dag::Model> hand = dag::LoadModel("hand");
    const dag::glove::Calibration loaded = dag::glove::ReadCalibration(calibration_path);
    auto report = [](const std::string& event) {
      std::cerr << "glove-view: " << event << std::endl;
    };
    dag::glove::GloveStream stream(port, stream_options, report, nullptr);
    stream.Start();
    if (stream.sensors() != loaded.sensors) {
      std::cerr << "glove-view: " << calibration_path << " is for a " << loaded.sensors
                << "-sensor glove; the glove on " << port << " has " << stream.sensors()
                << "\n";
      return 2;
    }
    dag::glove::ViewOptions view_options;
    view_options.title = "glove-view: " + port;
    dag::glove::HandView view(*hand, loaded, view_options);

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
      if (!cv::imwrite(snapshot, view.Draw())) {
        std::cerr << "glove-view: cannot write " << snapshot << "\n";
        return 1;
      }
      std::printf("glove-view: %zu samples in %.2f s (%.1f per second from the glove)\n",
                  total.size(), elapsed, total.size() / std::max(elapsed, 1e-9));
      const std::string evaluate_what =
          "evaluate (model, " + std::to_string(hand->num_nodes()) + " nodes)";
      Report(evaluate_what.c_str(), evaluate);
      Report("draw (render + panel)", draw);
      Report("per sample", total);
      std::printf("wrote %s\n", snapshot.c_str());
      return 0;
    }

    // The window, with the latest sample drawn as often as the screen allows.
    dag::glove::SampleReader reader(&stream, nullptr);
    const char* window = "glove-view";
    const char* bars = "glove-view calibration";
    cv::namedWindow(window, cv::WINDOW_AUTOSIZE);
    cv::namedWindow(bars, cv::WINDOW_NORMAL);
    Trackbars t;
    cv::createTrackbar("sensor", bars, nullptr, dag::glove::kSensors - 1);
    cv::createTrackbar("gain %", bars, nullptr, 150);
    cv::createTrackbar("offset +-50", bars, nullptr, 100);
    cv::setTrackbarMin("gain %", bars, 50);
    cv::setTrackbarPos("sensor", bars, t.sensor);
    std::array<int, dag::glove::kSensors> gain_percent, offset_shift;
    gain_percent.fill(100);
    offset_shift.fill(50);
    dag::glove::Sample sample;
    while (true) {
      t.sensor = cv::getTrackbarPos("sensor", bars);
      if (t.sensor != t.shown_sensor) {
        cv::setTrackbarPos("gain %", bars, gain_percent[t.sensor]);
        cv::setTrackbarPos("offset +-50", bars, offset_shift[t.sensor]);
        t.shown_sensor = t.sensor;
      }
      gain_percent[t.sensor] = std::max(50, cv::getTrackbarPos("gain %", bars));
      offset_shift[t.sensor] = cv::getTrackbarPos("offset +-50", bars);
      dag::glove::Calibration adjusted = loaded;
      for (int k = 0; k < dag::glove::kSensors; ++k) {
        adjusted.gain[k] = loaded.gain[k] * gain_percent[k] / 100.0;
        adjusted.offset[k] = loaded.offset[k] + (offset_shift[k] - 50);
      }
      view.set_calibration(adjusted);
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
    std::cerr << "glove-view: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
