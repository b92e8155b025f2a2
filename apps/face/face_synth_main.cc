// face-synth: a video of the face model with a known truth (see synth.h).
//   face-synth --output video.avi --truth truth.jsonl [--frames N] [--size WxH]
//              [--seed N] [--noise SIGMA] [--motion SCALE] [--occlude A:B]
//              [--exit A:B] [--cut N] [--model NAME]
#include <iostream>
#include <opencv2/videoio.hpp>
#include <string>

#include "cli.h"
#include "dag/dag.h"
#include "synth.h"

int main(int argc, char** argv) {
  dag::face::SynthOptions o;
  std::string output, truth_path, model_name = "face";
  dag::CommandLine cli(
      "face-synth",
      "face-synth -o VIDEO.avi --truth TRUTH.jsonl [--frames N] [--size WxH] "
      "[--seed N]\n"
      "                  [--noise SIGMA] [--motion SCALE] [--occlude A:B] "
      "[--exit A:B] [--cut N]\n"
      "                  [--model NAME]",
      "A video of the face model (MJPG .avi) moving, talking and blinking, "
      "with the\ntruth of every frame as JSON lines (apps/face/README.md).");
  cli.Text("--output", &output).Alias("-o").Help("VIDEO.avi", "the video");
  cli.Text("--truth", &truth_path)
      .Help("TRUTH.jsonl", "the truth: one JSON line per frame (- for standard output)");
  cli.Text("--model", &model_name).Help("NAME", "the face model (default face)");
  cli.Whole("--frames", "wants a whole number, 1..100000", 1, 100000, &o.frames)
      .Help("N", "the video's length (default 120)");
  cli.Option("--size", "wants WxH, 16..8192 each, e.g. 640x480",
             [&](const std::string& value) {
               return dag::ParseSize(value, 16, 8192, &o.width, &o.height);
             })
      .Help("WxH", "the frame's size in pixels (default 640x480)");
  cli.Whole("--seed", "wants a whole number, 0..1073741824", 0, 1 << 30, &o.seed)
      .Help("N", "the motion's and the person's random seed (default 1)");
  cli.Number("--noise", "wants grey levels, 0..100", 0, 100, &o.noise_sigma)
      .Help("SIGMA", "pixel noise, grey levels (default 2)");
  cli.Number("--motion", "wants a scale, 0..3", 0, 3, &o.motion)
      .Help("SCALE", "scales the motion's amplitudes (default 1)");
  for (const char* name : {"--occlude", "--exit"}) {
    const bool exit = std::string(name) == "--exit";
    cli.Option(name, "wants frames A:B, 0 <= A < B",
               [&o, exit](const std::string& value) {
                 std::pair<int, int> range;
                 if (!dag::face::ParseRange(value, &range)) return false;
                 (exit ? o.exits : o.occlusions).push_back(range);
                 return true;
               })
        .Help("A:B", exit ? "the face leaves the picture in frames [A, B) (repeatable)"
                          : "something covers the face in frames [A, B) (repeatable)");
  }
  cli.Whole("--cut", "wants a frame, 0..100000", 0, 100000, &o.cut)
      .Help("N", "a hard cut to another person at frame N (less than --frames)");
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  if (output.empty()) return cli.Usage("--output is required");
  if (truth_path.empty()) return cli.Usage("--truth is required");
  if (output == "-") return cli.Usage("--output -: a video cannot go to standard output");
  if (dag::Extension(output) != ".avi") {
    return cli.Usage("--output " + output + ": face-synth writes MJPG .avi videos");
  }
  if (o.cut >= o.frames) {
    return cli.Usage("--cut " + std::to_string(o.cut) + " is not a frame of the " +
                     std::to_string(o.frames) + " (--frames)");
  }
  const std::string same = dag::SameOutputs({{"--output", output}, {"--truth", truth_path}});
  if (!same.empty()) return cli.Usage(same);
  try {
    dag::OutputFile video(output), truth(truth_path);  // checked before the work
    const std::unique_ptr<dag::Model> model = dag::ModelFromOption(model_name);
    dag::face::FaceSynth synth(*model, o);
    cv::VideoWriter writer(video.WriterPath(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                           o.fps, cv::Size(o.width, o.height));
    if (!writer.isOpened()) return cli.Fail("cannot write " + output + " as a video");
    writer.set(cv::VIDEOWRITER_PROP_QUALITY, 95);
    for (int f = 0; f < o.frames; ++f) {
      dag::face::FrameRecord record;
      writer.write(synth.Render(f, &record));
      truth.Write(dag::face::ToJsonLine(record) + "\n");
    }
    writer.release();
    video.Commit();
    truth.Commit();
    std::cerr << "face-synth: " << o.frames << " frames -> " << output << ", truth -> "
              << truth_path << "\n";
  } catch (const dag::UsageError& e) {
    return cli.Refuse(e.what());
  } catch (const std::exception& e) {
    return cli.Fail(e.what());
  }
  return dag::kExitOk;
}
