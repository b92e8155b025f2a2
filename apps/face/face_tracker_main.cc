// face-tracker: follows a face in a video with a compiled deformable model and
// Ceres every frame (see tracker.h).
//   face-tracker --input VIDEO | --camera N [--model NAME] [-o track.jsonl]
//                [--overlay out.avi] [--plot params.png] [--no-display]
//                [--times times.json]
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>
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

}  // namespace

int main(int argc, char** argv) {
  std::string input, model_name = "face", output = "-", overlay, plot, times_path;
  int camera_index = -1;
  bool no_display = false;
  dag::CommandLine cli(
      "face-tracker",
      "face-tracker --input VIDEO | --camera N [--model NAME] [-o TRACK.jsonl]\n"
      "                    [--overlay OUT.avi] [--plot PARAMS.png] [--no-display] "
      "[--times TIMES.json]",
      "Follows a face in a video with the compiled face model and Ceres, "
      "frame by frame,\nand writes one JSON line per frame (apps/face/README.md).");
  cli.Text("--input", &input).Help("VIDEO", "the video file to track");
  cli.Whole("--camera", "wants a camera number, 0..99", 0, 99, &camera_index)
      .Help("N", "a live camera instead (/dev/videoN)");
  cli.Text("--model", &model_name).Help("NAME", "the face model (default face)");
  cli.Text("--output", &output)
      .Alias("-o")
      .Help("TRACK.jsonl", "the track, one JSON line per frame (default -, standard output)");
  cli.Text("--overlay", &overlay).Help("OUT.avi", "the video with the mask drawn over it (MJPG)");
  cli.Text("--plot", &plot).Help("PARAMS.png", "a plot of the parameters over the frames");
  cli.Flag("--no-display", &no_display).Help("", "no window (also when DISPLAY is not set)");
  cli.Text("--times", &times_path)
      .Help("TIMES.json", "CPU seconds by stage (decode, detect, flow, model, solve, draw)");
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  bool display = !no_display;
  if (input.empty() == (camera_index < 0)) return cli.Usage("give one of --input VIDEO and --camera N");
  if (!overlay.empty()) {
    if (overlay == "-") return cli.Usage("--overlay -: a video cannot go to standard output");
    if (dag::Extension(overlay) != ".avi") {
      return cli.Usage("--overlay " + overlay + ": face-tracker writes MJPG .avi videos");
    }
  }
  if (!plot.empty() && (dag::Extension(plot).empty() || !cv::haveImageWriter("x" + dag::Extension(plot)))) {
    return cli.Usage("--plot " + plot + ": no image format has this extension (.png, .jpg, .bmp, .tif, ...)");
  }
  const std::string same = dag::SameOutputs(
      {{"--output", output}, {"--overlay", overlay}, {"--plot", plot}, {"--times", times_path}});
  if (!same.empty()) return cli.Usage(same);
  if (!input.empty()) {
    struct stat st;
    if (stat(input.c_str(), &st) != 0) return cli.Fail(input + ": no such file");
    if (!S_ISREG(st.st_mode) || access(input.c_str(), R_OK) != 0) {
      return cli.Fail(input + ": not a readable file");
    }
  }
  try {
    // Every output is checked before the work.
    dag::OutputFile out_file(output);
    std::unique_ptr<dag::OutputFile> overlay_file, plot_file, times_file;
    if (!overlay.empty()) overlay_file = std::make_unique<dag::OutputFile>(overlay);
    if (!plot.empty()) plot_file = std::make_unique<dag::OutputFile>(plot);
    if (!times_path.empty()) times_file = std::make_unique<dag::OutputFile>(times_path);
    const std::unique_ptr<dag::Model> model = dag::ModelFromOption(model_name);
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
      return cli.Fail((input.empty() ? "camera " + std::to_string(camera_index) : input) +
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
    cv::VideoWriter writer;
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
      out_file.Write(dag::face::ToJsonLine(record) + "\n");
      if (!overlay.empty() || display) {
        const double t0 = dag::face::ThreadSeconds();
        cv::Mat drawn = frame.clone();
        tracker.DrawOverlay(record, &drawn);
        if (!overlay.empty()) {
          if (!writer.isOpened() &&
              !writer.open(overlay_file->WriterPath(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                           drawn.size())) {
            return cli.Fail("cannot write " + overlay + " as a video");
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
    if (records.empty()) return cli.Fail((input.empty() ? "camera" : input) + ": no frame could be read");
    // A file that ends before the frame count of its header: truncated or
    // damaged at the end. What was read is tracked and written.
    const int last_frame = records.back().frame;
    if (!input.empty() && !quit && total > 0 && last_frame + 1 < total) {
      std::cerr << "face-tracker: warning: " << input << " ends after frame " << last_frame
                << " of the " << total << " its header gives (truncated or damaged?)\n";
    }
    writer.release();
    if (plot_file) {
      std::vector<uchar> png;
      if (!cv::imencode(dag::Extension(plot), dag::face::PlotParams(*model, records), png)) {
        return cli.Fail("cannot encode the plot as " + dag::Extension(plot));
      }
      plot_file->Write(std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
      plot_file->Commit();
    }
    out_file.Commit();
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
    if (times_file) {
      std::ostringstream t;
      t << "{\"frames\": " << times->frames << ", \"decode\": " << times->decode << ", \"detect\": "
        << times->detect << ", \"flow\": " << times->flow << ", \"model\": " << times->model
        << ", \"solve\": " << times->solve << ", \"draw\": " << times->draw << ", \"solves\": " << times->solves
        << ", \"iterations\": " << times->iterations << ", \"detections\": " << times->detections << "}\n";
      times_file->Write(t.str());
      times_file->Commit();
    }
  } catch (const dag::UsageError& e) {
    return cli.Refuse(e.what());
  } catch (const std::exception& e) {
    return cli.Fail(e.what());
  }
  return dag::kExitOk;
}
