// face-tracker: follows a face in a video with a compiled deformable model and
// Ceres every frame (see tracker.h).
//   face-tracker --input VIDEO | --camera N [--model NAME] [--output track.jsonl]
//                [--overlay out.avi] [--plot params.png] [--no-display]
//                [--times times.json]
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <sys/stat.h>

#include "cli.h"
#include "dag/dag.h"
#include "plot.h"
#include "tracker.h"

namespace {

const char kUsage[] =
    "usage: face-tracker --input VIDEO | --camera N [--model NAME] [--output track.jsonl]\n"
    "                    [--overlay out.avi] [--plot params.png] [--no-display]\n"
    "                    [--times times.json]\n";

// Sends fd 2 to /dev/null for its lifetime (libraries that print).
class QuietStderr {
 public:
  QuietStderr() : saved_(dup(2)) {
    const int null = open("/dev/null", O_WRONLY);
    if (null >= 0) {
      dup2(null, 2);
      close(null);
    }
  }
  ~QuietStderr() {
    if (saved_ >= 0) {
      dup2(saved_, 2);
      close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_;
};

int Usage(const std::string& message) { return dag::face::Fail("face-tracker", message + "\n" + kUsage); }

}  // namespace

int main(int argc, char** argv) {
  using dag::face::Fail;
  std::string input, model_name = "face", output, overlay, plot, times_path;
  int camera_index = -1;
  bool display = true;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (arg == "--no-display") {
      display = false;
    } else if (arg == "--input" && has_value) {
      input = argv[++i];
    } else if (arg == "--camera" && has_value) {
      if (!dag::face::ParseInt(argv[++i], 0, 99, &camera_index)) return Usage("--camera wants a number");
    } else if (arg == "--model" && has_value) {
      model_name = argv[++i];
    } else if (arg == "--output" && has_value) {
      output = argv[++i];
    } else if (arg == "--overlay" && has_value) {
      overlay = argv[++i];
    } else if (arg == "--plot" && has_value) {
      plot = argv[++i];
    } else if (arg == "--times" && has_value) {
      times_path = argv[++i];
    } else {
      return Usage("unexpected argument '" + arg + "'");
    }
  }
  if (input.empty() == (camera_index < 0)) return Usage("give one of --input VIDEO and --camera N");
  if (!input.empty()) {
    struct stat st;
    if (stat(input.c_str(), &st) != 0) return Fail("face-tracker", input + ": no such file");
    if (!S_ISREG(st.st_mode) || access(input.c_str(), R_OK) != 0) {
      return Fail("face-tracker", input + ": not a readable file");
    }
  }
  try {
    const std::unique_ptr<dag::Model> model = dag::LoadModel(model_name);
    cv::VideoCapture video;
    // OpenCV and FFmpeg write their own complaints about a bad file to stderr;
    // face-tracker says it once, in its own words.
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    bool opened;
    {
      QuietStderr quiet;
      opened = !input.empty() ? video.open(input, cv::CAP_FFMPEG) : video.open(camera_index);
    }
    if (!opened) {
      return Fail("face-tracker", (input.empty() ? "camera " + std::to_string(camera_index) : input) +
                                      ": cannot open as a video");
    }
    const int total = static_cast<int>(video.get(cv::CAP_PROP_FRAME_COUNT));
    double fps = video.get(cv::CAP_PROP_FPS);
    if (!(fps > 0 && fps < 1000)) fps = 25;
    if (display && getenv("DISPLAY") == nullptr) {
      std::cerr << "face-tracker: no display (DISPLAY is not set); running without a window\n";
      display = false;
    }
    dag::face::FaceTracker tracker(*model);
    dag::face::StageTimes* times = tracker.mutable_times();
    std::unique_ptr<dag::face::AtomicFile> out_file, overlay_file;
    std::ofstream out_stream;
    std::ostream* lines = &std::cout;
    if (!output.empty()) {
      out_file = std::make_unique<dag::face::AtomicFile>(output);
      out_stream.open(out_file->temp_path());
      if (!out_stream) return Fail("face-tracker", output + ": cannot write");
      lines = &out_stream;
    }
    cv::VideoWriter writer;
    if (!overlay.empty()) overlay_file = std::make_unique<dag::face::AtomicFile>(overlay);
    std::vector<dag::face::FrameRecord> records;
    int failures = 0, tracked = 0;
    bool quit = false;
    cv::Mat frame;
    for (;;) {
      bool ok;
      {
        const double t0 = dag::face::ThreadSeconds();
        QuietStderr quiet;
        ok = video.read(frame);
        times->decode += dag::face::ThreadSeconds() - t0;
      }
      if (!ok || frame.empty() || frame.type() != CV_8UC3) {
        // A damaged stretch of a file: try on a little before giving up.
        if (!input.empty() && ++failures < 10 && total > 0 &&
            video.get(cv::CAP_PROP_POS_FRAMES) < total) {
          continue;
        }
        break;
      }
      failures = 0;
      if (!records.empty() && (frame.cols != tracker.camera().width() ||
                               frame.rows != tracker.camera().height())) {
        continue;  // a frame of another size: damaged, skipped
      }
      dag::face::FrameRecord record = tracker.Process(frame);
      if (!input.empty()) {
        const double pos = video.get(cv::CAP_PROP_POS_FRAMES);
        if (pos >= 1) record.frame = static_cast<int>(pos) - 1;
      }
      tracked += record.tracking;
      *lines << dag::face::ToJsonLine(record) << "\n";
      if (!overlay.empty() || display) {
        const double t0 = dag::face::ThreadSeconds();
        cv::Mat drawn = frame.clone();
        tracker.DrawOverlay(record, &drawn);
        if (!overlay.empty()) {
          if (!writer.isOpened() &&
              !writer.open(overlay_file->temp_path(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                           drawn.size())) {
            return Fail("face-tracker", overlay + ": cannot write video");
          }
          writer.write(drawn);
        }
        if (display) {
          cv::imshow("face-tracker", drawn);
          // Esc, q or closing the window stops (what was tracked is written
          // as usual); space holds the frame until the next space.
          auto open = [] { return cv::getWindowProperty("face-tracker", cv::WND_PROP_VISIBLE) > 0; };
          int key = cv::waitKey(1) & 0xff;
          if (key == ' ') {
            do key = cv::waitKey(100) & 0xff;
            while (key != ' ' && key != 27 && key != 'q' && open());
          }
          quit = key == 27 || key == 'q' || !open();
        }
        times->draw += dag::face::ThreadSeconds() - t0;
      }
      records.push_back(std::move(record));
      if (quit) break;
      if (!input.empty() && records.size() % 30 == 0) {
        std::cerr << "face-tracker: frame " << records.size() << "/" << total << ", tracked " << tracked
                  << "\n";
      }
    }
    if (records.empty()) return Fail("face-tracker", (input.empty() ? "camera" : input) + ": no frame could be read");
    if (!output.empty()) {
      out_stream.close();
      if (!out_stream) return Fail("face-tracker", output + ": write failed");
    } else {
      std::cout.flush();
    }
    writer.release();
    if (!plot.empty()) {
      dag::face::AtomicFile plot_file(plot);
      if (!cv::imwrite(plot_file.temp_path(), dag::face::PlotParams(*model, records))) {
        return Fail("face-tracker", plot + ": cannot write");
      }
      plot_file.Commit();
    }
    if (out_file) out_file->Commit();
    if (overlay_file) overlay_file->Commit();
    const double n = std::max<long>(1, times->frames);
    const double total_s = times->decode + times->detect + times->flow + times->model + times->solve + times->draw;
    std::fprintf(stderr,
                 "face-tracker: %zu frames, %d tracked; per frame (ms, CPU): decode %.2f, detect %.2f, "
                 "flow %.2f, model %.2f, solve %.2f, draw %.2f, total %.2f (%.0f fps); Ceres %.1f "
                 "iterations per solve\n",
                 records.size(), tracked, 1e3 * times->decode / n, 1e3 * times->detect / n,
                 1e3 * times->flow / n, 1e3 * times->model / n, 1e3 * times->solve / n, 1e3 * times->draw / n,
                 1e3 * total_s / n, n / std::max(1e-9, total_s),
                 static_cast<double>(times->iterations) / std::max<long>(1, times->solves));
    if (!times_path.empty()) {
      std::ofstream t(times_path);
      t << "{\"frames\": " << times->frames << ", \"decode\": " << times->decode << ", \"detect\": "
        << times->detect << ", \"flow\": " << times->flow << ", \"model\": " << times->model
        << ", \"solve\": " << times->solve << ", \"draw\": " << times->draw << ", \"solves\": " << times->solves
        << ", \"iterations\": " << times->iterations << ", \"detections\": " << times->detections << "}\n";
    }
  } catch (const std::exception& e) {
    return Fail("face-tracker", e.what());
  }
  return 0;
}
