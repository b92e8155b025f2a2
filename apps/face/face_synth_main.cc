// face-synth: a video of the face model with a known truth (see synth.h).
//   face-synth --output video.avi --truth truth.jsonl [--frames N] [--size WxH]
//              [--seed N] [--noise SIGMA] [--motion SCALE] [--occlude A:B]
//              [--exit A:B] [--cut N] [--model NAME]
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <opencv2/videoio.hpp>
#include <string>

#include "cli.h"
#include "dag/dag.h"
#include "synth.h"

int main(int argc, char** argv) {
  using dag::face::Fail;
  dag::face::SynthOptions o;
  std::string output, truth_path, model_name = "face";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    const std::string value = has_value ? argv[i + 1] : "";
    if (arg == "--help" || arg == "-h") {
      std::cout << "usage: face-synth --output VIDEO.avi --truth TRUTH.jsonl "
                   "[--frames N] [--size WxH] [--seed N]\n"
                   "                  [--noise SIGMA] [--motion SCALE] "
                   "[--occlude A:B] [--exit A:B] [--cut N] [--model NAME]\n";
      return 0;
    }
    if (!has_value) return Fail("face-synth", "unexpected argument '" + arg + "'");
    ++i;
    bool ok = true;
    if (arg == "--output") {
      output = value;
    } else if (arg == "--truth") {
      truth_path = value;
    } else if (arg == "--model") {
      model_name = value;
    } else if (arg == "--frames") {
      ok = dag::face::ParseInt(value, 1, 100000, &o.frames);
    } else if (arg == "--size") {
      ok = dag::face::ParseSize(value, &o.width, &o.height);
    } else if (arg == "--seed") {
      int seed = 0;
      ok = dag::face::ParseInt(value, 0, 1 << 30, &seed);
      o.seed = static_cast<unsigned>(seed);
    } else if (arg == "--noise") {
      ok = dag::face::ParseDouble(value, 0, 100, &o.noise_sigma);
    } else if (arg == "--motion") {
      ok = dag::face::ParseDouble(value, 0, 3, &o.motion);
    } else if (arg == "--occlude" || arg == "--exit") {
      std::pair<int, int> range;
      ok = dag::face::ParseRange(value, &range);
      (arg == "--exit" ? o.exits : o.occlusions).push_back(range);
    } else if (arg == "--cut") {
      ok = dag::face::ParseInt(value, 0, 100000, &o.cut);
    } else {
      return Fail("face-synth", "unexpected argument '" + arg + "'");
    }
    if (!ok) return Fail("face-synth", "bad value '" + value + "' for " + arg);
  }
  if (output.empty()) return Fail("face-synth", "--output is required");
  if (truth_path.empty()) return Fail("face-synth", "--truth is required");
  try {
    const std::unique_ptr<dag::Model> model = dag::LoadModel(model_name);
    dag::face::FaceSynth synth(*model, o);
    dag::face::AtomicFile video(output), truth(truth_path);
    cv::VideoWriter writer(video.temp_path(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                           o.fps, cv::Size(o.width, o.height));
    if (!writer.isOpened()) return Fail("face-synth", output + ": cannot write video");
    writer.set(cv::VIDEOWRITER_PROP_QUALITY, 95);
    std::ofstream lines(truth.temp_path());
    if (!lines) return Fail("face-synth", truth_path + ": cannot write");
    for (int f = 0; f < o.frames; ++f) {
      dag::face::FrameRecord record;
      writer.write(synth.Render(f, &record));
      lines << dag::face::ToJsonLine(record) << "\n";
    }
    writer.release();
    lines.close();
    if (!lines) return Fail("face-synth", truth_path + ": write failed");
    video.Commit();
    truth.Commit();
    std::cerr << "face-synth: " << o.frames << " frames -> " << output << ", truth -> "
              << truth_path << "\n";
  } catch (const std::exception& e) {
    return Fail("face-synth", e.what());
  }
  return 0;
}
