// The face tracker on face-synth's sequences (the truth is known), the schema
// of its output, and face-tracker's handling of bad input.
#include <gtest/gtest.h>
#include "test_paths.h"  // DAG_*: paths of the tests' files
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>

#include "dag/dag.h"
#include "scene.h"
#include "synth.h"
#include "tracker.h"

namespace dag::face {
namespace {

const Model& FaceModel() {
  static const std::unique_ptr<Model> model = LoadModel("face");
  return *model;
}

// Mean distance of the six landmarks of two records (both must have them);
// with `width` > 0, of those whose true place is inside [0, width) only.
double LandmarkError(const FrameRecord& truth, const FrameRecord& tracked, double width = 0) {
  double sum = 0;
  int n = 0;
  for (const char* name : kTrackedLandmarks) {
    const Eigen::Vector2d* a = truth.Landmark(name);
    const Eigen::Vector2d* b = tracked.Landmark(name);
    if (a == nullptr || b == nullptr) return HUGE_VAL;
    if (width > 0 && !(a->x() >= 0 && a->x() < width)) continue;
    sum += (*a - *b).norm();
    ++n;
  }
  return n ? sum / n : 0.0;
}

struct Sequence {
  std::vector<FrameRecord> truth, tracked;
};

// Renders a sequence and tracks it frame by frame, in memory (no video codec).
Sequence TrackSynthetic(SynthOptions options, int* acquisitions = nullptr,
                        int* preparations = nullptr, int* cache_preparations = nullptr) {
  FaceSynth synth(FaceModel(), options);
  FaceTracker tracker(FaceModel());
  Sequence run;
  if (acquisitions) *acquisitions = 0;
  for (int f = 0; f < options.frames; ++f) {
    FrameRecord truth;
    const cv::Mat image = synth.Render(f, &truth);
    run.truth.push_back(truth);
    run.tracked.push_back(tracker.Process(image));
    EXPECT_EQ(run.tracked.back().frame, f);
    if (acquisitions && tracker.info().event == "acquired") ++*acquisitions;
  }
  if (preparations) *preparations = tracker.preparations();
  if (cache_preparations) *cache_preparations = tracker.cache_preparations();
  return run;
}

SynthOptions Small(int frames) {
  SynthOptions o;
  o.width = 320;
  o.height = 240;
  o.frames = frames;
  return o;
}

// The acquisition alone: the first frame of `options`' sequence, with
// face-synth's noise drawn from seed 1.
Sequence FirstFrame(SynthOptions options) {
  options.frames = 1;
  options.noise_seed = 1;
  return TrackSynthetic(options);
}

TEST(FaceTracker, FollowsASyntheticFaceWithinTwoPixels) {
  int acquisitions = 0, preparations = 0, cache_preparations = 0;
  const Sequence run = TrackSynthetic(Small(60), &acquisitions, &preparations, &cache_preparations);
  // One person, found once: the shape is prepared once (Model::Prepare), and
  // the solver's cache, whose static block is held, prepares once too.
  EXPECT_EQ(acquisitions, 1);
  EXPECT_EQ(preparations, 1);
  EXPECT_EQ(cache_preparations, 1);
  double sum = 0, worst = 0;
  for (int f = 0; f < 60; ++f) {
    ASSERT_TRUE(run.truth[f].tracking);
    ASSERT_TRUE(run.tracked[f].tracking) << "frame " << f;
    const double e = LandmarkError(run.truth[f], run.tracked[f]);
    sum += e;
    worst = std::max(worst, e);
  }
  // At 320x240 the face is about 95 pixels wide.
  EXPECT_LT(sum / 60, 2.0);
  EXPECT_LT(worst, 4.0);
}

// The length of the nose, which the rims and the detector's box say nothing
// of, from the nostrils at the acquisition: both people of face-synth, one
// with a shorter nose than the mask's (-2 mm), one with a longer (+2 mm).
TEST(FaceTracker, AcquisitionMeasuresTheNoseFromTheNostrils) {
  for (const int cut : {-1, 0}) {
    SynthOptions o;  // 640x480: the nostrils are a few pixels across
    o.cut = cut;
    const Sequence run = FirstFrame(o);
    ASSERT_TRUE(run.tracked[0].tracking) << "cut " << cut;
    const double truth = run.truth[0].Param("nose_length");
    EXPECT_NEAR(std::fabs(truth), 2.0, 1e-9);
    // Without the nostrils the fit left it at the mask's 0. With them it has
    // the right sign and about the right size: over noise seeds 1..8 the
    // first person's -2 comes out -2.2 to -2.6 and the second's +2 1.6 to
    // 1.7. (With the second's jaw, open by 0.08, acquired closed, the lower
    // face came out long instead, the nostrils low and the nose 0.65 to 1.56:
    // see AcquisitionFindsTheJawSlightlyOpen.)
    const double found =
        run.tracked[0].Param("nose_length") * (truth > 0 ? 1 : -1);
    EXPECT_GT(found, 1.0) << "cut " << cut;
    EXPECT_LT(found, 4.0) << "cut " << cut;
  }
}

// The chin and jaw from their colour: at face-synth's seeds 3 and 4 the
// shaded skin at the chin is as bright as the background behind it, so in
// grey the rim took the shading's edge, a few millimetres up the chin, and the
// lower face was acquired short (face_height 0.92 for 0.96, the chin 8.7 and
// 6.5 pixels high at 640x480 in tools/face-bench). The colour shows the border.
TEST(FaceTracker, AcquisitionFindsTheChinAgainstABackgroundAsDark) {
  for (const unsigned seed : {3u, 4u}) {
    SynthOptions o;
    o.seed = seed;
    const Sequence run = FirstFrame(o);
    ASSERT_TRUE(run.tracked[0].tracking) << "seed " << seed;
    const Eigen::Vector2d* truth = run.truth[0].Landmark("chin");
    const Eigen::Vector2d* found = run.tracked[0].Landmark("chin");
    ASSERT_TRUE(truth && found);
    EXPECT_LT((*truth - *found).norm(), 2.0) << "seed " << seed;
    EXPECT_NEAR(run.tracked[0].Param("face_height"), run.truth[0].Param("face_height"), 0.02)
        << "seed " << seed;
  }
}

// The eyes' spacing: face-synth's person has the eye centres 2 mm further
// apart than the mask. The acquisition searched an eye rim's edge at its
// corners too, along the eye's axis, where the opening narrows to nothing:
// the edge found sat inside the corner, the eyes came out narrower and, the
// model widening an eye only by moving it, closer together: at 320x240 the
// outer corners 1.3 to 2.0 pixels (1.6 on the mean) too close over seeds 1-5,
// eye_spacing -0.2 to -0.6 mm. Without the corners: 0.1 to 1.5 pixels (0.7),
// -0.04 to 0.4 mm.
TEST(FaceTracker, AcquisitionDoesNotPullTheEyesTogether) {
  double apart = 0, spacing = 0;
  const int seeds = 5;
  for (int seed = 1; seed <= seeds; ++seed) {
    SynthOptions o = Small(1);
    o.seed = static_cast<unsigned>(seed);
    const Sequence run = FirstFrame(o);
    ASSERT_TRUE(run.tracked[0].tracking) << "seed " << seed;
    ASSERT_NEAR(run.truth[0].Param("eye_spacing"), 2.0, 1e-9);
    auto separation = [](const FrameRecord& r) {
      return (*r.Landmark("left_eye_outer") - *r.Landmark("right_eye_outer")).norm();
    };
    apart += separation(run.tracked[0]) - separation(run.truth[0]);
    spacing += run.tracked[0].Param("eye_spacing");
  }
  EXPECT_GT(apart / seeds, -1.0);
  EXPECT_LT(apart / seeds, 1.0);
  EXPECT_GT(spacing / seeds, 0.0);  // wider apart than the mask's, as they are
}

// The jaw at the acquisition: a new person's is held at each start (closed,
// half open) while the lower face's height is fitted, and only then free near
// it. Held to the end, face-synth's second person, whose jaw is open by 0.08,
// was acquired with it closed and the lower face 0.03 long; now 0.06 open. The
// first person's, closed, must stay closed.
TEST(FaceTracker, AcquisitionFindsTheJawSlightlyOpen) {
  for (const int cut : {-1, 0}) {
    SynthOptions o;
    o.cut = cut;
    const Sequence run = FirstFrame(o);
    ASSERT_TRUE(run.tracked[0].tracking) << "cut " << cut;
    EXPECT_NEAR(run.truth[0].Param("jaw"), cut < 0 ? 0.0 : 0.08, 0.005) << "cut " << cut;
    EXPECT_NEAR(run.tracked[0].Param("jaw"), run.truth[0].Param("jaw"), 0.04) << "cut " << cut;
  }
}

// The smiles at 640x480 over 120 frames (they rise to 0.5 and fall back, each
// at its own pace). Acquired on the mouth rim's strongest step (the lips'
// outer borders), the smiles were 0.26 and 0.16 off on the mean, the
// landmarks 1.17 pixels: the flow keeps what the acquisition got wrong. With
// the opening's border at the acquisition too (and the jaw free near its
// start at its end), 0.12 and 0.05, and 0.69 pixels.
TEST(FaceTracker, FollowsTheSmiles) {
  SynthOptions o;
  o.frames = 120;
  o.noise_seed = 1;
  const Sequence run = TrackSynthetic(o);
  double left = 0, right = 0, landmarks = 0;
  for (int f = 0; f < o.frames; ++f) {
    ASSERT_TRUE(run.tracked[f].tracking) << "frame " << f;
    left += std::fabs(run.tracked[f].Param("smile_left") - run.truth[f].Param("smile_left"));
    right += std::fabs(run.tracked[f].Param("smile_right") - run.truth[f].Param("smile_right"));
    landmarks += LandmarkError(run.truth[f], run.tracked[f]);
  }
  EXPECT_LT(left / o.frames, 0.15);
  EXPECT_LT(right / o.frames, 0.15);
  EXPECT_LT(landmarks / o.frames, 0.9);
}

TEST(FaceTracker, FollowsTheJawOpening) {
  const Sequence run = TrackSynthetic(Small(60));
  // The jaw opens and closes twice in 60 frames (up to 0.64): the track must
  // follow it, not sit at a constant.
  double err = 0, lo = HUGE_VAL, hi = -HUGE_VAL;
  for (int f = 0; f < 60; ++f) {
    const double jaw = run.tracked[f].Param("jaw");
    err += std::fabs(jaw - run.truth[f].Param("jaw"));
    lo = std::min(lo, jaw);
    hi = std::max(hi, jaw);
  }
  EXPECT_LT(err / 60, 0.12);
  EXPECT_GT(hi - lo, 0.4);
}

TEST(FaceTracker, LostWhileCoveredAndReacquiredAfter) {
  SynthOptions o = Small(80);
  o.occlusions = {{20, 50}};
  const Sequence run = TrackSynthetic(o);
  for (int f = 0; f < 18; ++f) EXPECT_TRUE(run.tracked[f].tracking) << "frame " << f;
  // Fully covered in the middle of the range: never "tracking".
  for (int f = 30; f < 40; ++f) EXPECT_FALSE(run.tracked[f].tracking) << "frame " << f;
  // Back within five frames after the cover has gone, and on the face, as
  // closely as an unoccluded face (FollowsASyntheticFace...): the face is found
  // again with whatever expression it has then.
  for (int f = 55; f < 80; ++f) {
    ASSERT_TRUE(run.tracked[f].tracking) << "frame " << f;
    EXPECT_LT(LandmarkError(run.truth[f], run.tracked[f]), 4.0) << "frame " << f;
  }
}

TEST(FaceTracker, LostWhenTheFaceLeavesThePicture) {
  SynthOptions o = Small(90);
  o.exits = {{20, 60}};
  const Sequence run = TrackSynthetic(o);
  for (int f = 0; f < 20; ++f) EXPECT_TRUE(run.tracked[f].tracking) << "frame " << f;
  int lost = 0;
  for (int f = 20; f < 60; ++f) {
    // Half out of the picture and moving fast (a face width in 20 frames):
    // either lost, or still on what is in the picture.
    if (run.tracked[f].tracking) {
      EXPECT_LT(LandmarkError(run.truth[f], run.tracked[f], o.width), 8.0) << "frame " << f;
    }
    lost += !run.tracked[f].tracking;
  }
  EXPECT_GE(lost, 10);
  for (int f = 70; f < 90; ++f) {
    ASSERT_TRUE(run.tracked[f].tracking) << "frame " << f;
    EXPECT_LT(LandmarkError(run.truth[f], run.tracked[f]), 4.0) << "frame " << f;
  }
}

TEST(FaceTracker, LostAtACutAndReacquiresTheNewFace) {
  SynthOptions o = Small(60);
  o.cut = 30;
  const Sequence run = TrackSynthetic(o);
  for (int f = 0; f < 30; ++f) EXPECT_TRUE(run.tracked[f].tracking) << "frame " << f;
  EXPECT_FALSE(run.tracked[30].tracking);
  EXPECT_FALSE(run.tracked[30].Landmark("nose_tip"));
  for (int f = 35; f < 60; ++f) {
    ASSERT_TRUE(run.tracked[f].tracking) << "frame " << f;
    EXPECT_LT(LandmarkError(run.truth[f], run.tracked[f]), 4.0) << "frame " << f;
  }
}

// face-synth's noise is its own stream: a frame is the same whatever else drew
// from OpenCV's global generator before it (it drew from that one, so a test's
// noise depended on which tests ran before it in the process).
TEST(FaceSynth, NoiseIsItsOwnStream) {
  SynthOptions o = Small(1);
  o.noise_seed = 7;
  const cv::Mat first = FaceSynth(FaceModel(), o).Render(0, nullptr);
  cv::Mat other(64, 64, CV_8UC3);
  cv::randu(other, 0, 255);
  const cv::Mat again = FaceSynth(FaceModel(), o).Render(0, nullptr);
  EXPECT_EQ(cv::norm(first, again, cv::NORM_INF), 0.0);
  o.noise_seed = 8;
  const cv::Mat reseeded = FaceSynth(FaceModel(), o).Render(0, nullptr);
  EXPECT_GT(cv::norm(first, reseeded, cv::NORM_INF), 0.0);  // the noise is drawn
}

TEST(FrameRecord, JsonLineRoundTrip) {
  FrameRecord r;
  r.frame = 7;
  r.tracking = true;
  r.params = {{"jaw", 0.25}, {"rot[0]", 1.0}};
  r.landmarks = {{"nose_tip", Eigen::Vector2d(10.5, 20.25)}};
  r.face_box = std::array<double, 4>{1, 2, 3, 4};
  const std::string line = ToJsonLine(r);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_NE(line.find("\"status\":\"tracking\""), std::string::npos);
  const FrameRecord back = ParseJsonLine(line);
  EXPECT_EQ(back.frame, 7);
  EXPECT_TRUE(back.tracking);
  EXPECT_EQ(back.Param("rot[0]"), 1.0);
  ASSERT_TRUE(back.Landmark("nose_tip"));
  EXPECT_EQ(*back.Landmark("nose_tip"), Eigen::Vector2d(10.5, 20.25));
  ASSERT_TRUE(back.face_box);
  EXPECT_EQ((*back.face_box)[3], 4);
  EXPECT_THROW(ParseJsonLine("{\"frame\": 1, \"status\": \"lostt\"}"), std::runtime_error);
}

// Runs a command; returns its exit status, stderr in *err.
int RunCommand(const std::string& command, std::string* err) {
  // One log per test: ctest runs the tests in parallel processes.
  const std::string log = testing::TempDir() + "/face_stderr_" +
                          testing::UnitTest::GetInstance()->current_test_info()->name() + ".txt";
  const int status = std::system((command + " 2>" + log).c_str());
  std::ifstream in(log);
  err->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool Exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

int CountLines(const std::string& path) {
  std::ifstream in(path);
  int n = 0;
  std::string line;
  while (std::getline(in, line)) n += !line.empty();
  return n;
}

TEST(FaceTrackerProgram, MissingInputIsOneLineAndStatusOne) {
  const std::string out = testing::TempDir() + "/missing_track.jsonl";
  std::remove(out.c_str());
  std::string err;
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input /nonexistent/video.avi --output " + out +
                           " --no-display",
                       &err),
            1);
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_NE(err.find("face-tracker: error: "), std::string::npos) << err;
  EXPECT_FALSE(Exists(out));
}

TEST(FaceTrackerProgram, UnreadableInputIsOneLineAndStatusOne) {
  const std::string bad = testing::TempDir() + "/not_a_video.avi";
  {
    std::ofstream f(bad);
    f << "this is not a video\n";
  }
  const std::string out = testing::TempDir() + "/bad_track.jsonl";
  const std::string overlay = testing::TempDir() + "/bad_overlay.avi";
  std::remove(out.c_str());
  std::string err;
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input " + bad + " --output " + out + " --overlay " +
                           overlay + " --no-display",
                       &err),
            1);
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(Exists(out));
  EXPECT_FALSE(Exists(overlay));
}

TEST(FaceTrackerProgram, SurvivesTheCorruptedClip) {
  const std::string clip = std::string(DAG_OPENCV_DATA) + "/Megamind_bugy.avi";
  ASSERT_TRUE(Exists(clip)) << clip << " (Debian's opencv-doc) is missing";
  const std::string out = testing::TempDir() + "/bugy_track.jsonl";
  std::string err;
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input " + clip + " --output " + out + " --no-display",
                       &err),
            0)
      << err;
  const std::vector<FrameRecord> records = ReadJsonLines(out);
  EXPECT_GT(records.size(), 20u);
  int tracked = 0;
  for (size_t i = 0; i < records.size(); ++i) {
    if (i > 0) {
      EXPECT_GT(records[i].frame, records[i - 1].frame);
    }
    tracked += records[i].tracking;
  }
  EXPECT_GT(tracked, 0);
}

TEST(FaceSynthProgram, WritesVideoAndTruth) {
  const std::string video = testing::TempDir() + "/synth.avi";
  const std::string truth = testing::TempDir() + "/synth.jsonl";
  std::string err;
  ASSERT_EQ(RunCommand(std::string(DAG_FACE_SYNTH) + " --output " + video + " --truth " + truth +
                           " --frames 12 --size 160x120",
                       &err),
            0)
      << err;
  EXPECT_EQ(CountLines(truth), 12);
  const std::vector<FrameRecord> records = ReadJsonLines(truth);
  EXPECT_NE(records[0].Param("face_width"), 1.0);  // not the generic mask
  EXPECT_TRUE(records[0].Landmark("chin"));
  // The tracker reads what face-synth wrote.
  const std::string out = testing::TempDir() + "/synth_track.jsonl";
  ASSERT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input " + video + " --output " + out + " --no-display",
                       &err),
            0)
      << err;
  EXPECT_EQ(CountLines(out), 12);
}

// A small video of face-synth's, made once (the output tests below track it).
const std::string& SmallVideo() {
  static const std::string video = [] {
    const std::string path = testing::TempDir() + "/small_synth.avi";
    const std::string truth = testing::TempDir() + "/small_synth.jsonl";
    std::system((std::string(DAG_FACE_SYNTH) + " -o " + path + " --truth " + truth +
                 " --frames 6 --size 160x120 2>/dev/null")
                    .c_str());
    return path;
  }();
  return video;
}

bool IsCharacterDevice(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

// Outputs are checked before the work: one line at once, nothing tracked,
// nothing written (they used to fail after the whole video, or never).
TEST(FaceTrackerProgram, BadOutputsFailAtOnce) {
  ASSERT_TRUE(Exists(SmallVideo()));
  const std::string dir = testing::TempDir() + "/bad_outputs";
  std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  const std::string track = dir + "/track.jsonl";
  const std::string run = std::string(DAG_FACE_TRACKER) + " --input " + SmallVideo() +
                          " --no-display --output " + track;
  const std::vector<std::pair<std::string, int>> cases = {
      {" --plot " + dir + "/p.xyz", 2},
      {" --plot " + dir + "/p", 2},
      {" --plot /nonexistent/p.png", 1},
      {" --times /nonexistent/t.json", 1},
      {" --overlay /nonexistent/o.avi", 1},
      {" --overlay " + dir + "/o.mp4", 2},
      {" --plot " + track.substr(0, track.size() - 6) + ".png --times " + track, 2},
  };
  for (const auto& [options, status] : cases) {
    std::string err;
    EXPECT_EQ(RunCommand(run + options, &err), status) << options << ": " << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << options << ": " << err;
    EXPECT_EQ(err.rfind("face-tracker: error: ", 0), 0u) << err;
    EXPECT_FALSE(Exists(track)) << options;
  }
  std::string err;
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input", &err), 2);
  EXPECT_EQ(err, "face-tracker: error: --input needs a value (face-tracker --help shows the usage)\n");
}

TEST(FaceTrackerProgram, DevNullStaysADeviceAndASymlinkIsFollowed) {
  ASSERT_TRUE(Exists(SmallVideo()));
  const std::string dir = testing::TempDir() + "/device_outputs";
  std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  ASSERT_EQ(symlink("/dev/null", (dir + "/overlay.avi").c_str()), 0);
  ASSERT_EQ(symlink("real.jsonl", (dir + "/track.jsonl").c_str()), 0);
  std::string err;
  ASSERT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input " + SmallVideo() +
                           " --no-display -o " + dir + "/track.jsonl --overlay " + dir +
                           "/overlay.avi --times /dev/null",
                       &err),
            0)
      << err;
  EXPECT_TRUE(IsCharacterDevice("/dev/null"));
  EXPECT_EQ(CountLines(dir + "/real.jsonl"), 6);
  struct stat st;
  ASSERT_EQ(lstat((dir + "/track.jsonl").c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode));
  ASSERT_EQ(RunCommand("ls -A " + dir + " > " + dir + ".ls", &err), 0);
  std::ifstream ls(dir + ".ls");
  const std::string listing((std::istreambuf_iterator<char>(ls)), std::istreambuf_iterator<char>());
  EXPECT_EQ(listing, "overlay.avi\nreal.jsonl\ntrack.jsonl\n");
}

// A video cut short (its header still counts every frame) ends with a line
// that says so; what was read is tracked.
TEST(FaceTrackerProgram, ATruncatedVideoSaysSo) {
  ASSERT_TRUE(Exists(SmallVideo()));
  const std::string cut = testing::TempDir() + "/truncated.avi";
  struct stat st;
  ASSERT_EQ(stat(SmallVideo().c_str(), &st), 0);
  std::string err;
  ASSERT_EQ(RunCommand("head -c " + std::to_string(st.st_size / 2) + " " + SmallVideo() + " > " + cut, &err), 0);
  const std::string out = testing::TempDir() + "/truncated.jsonl";
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input " + cut + " --no-display -o " + out, &err), 0)
      << err;
  EXPECT_NE(err.find("face-tracker: warning: " + cut + " ends after frame "), std::string::npos) << err;
  EXPECT_NE(err.find(" of the 6 its header gives"), std::string::npos) << err;
  EXPECT_GT(CountLines(out), 0);
  EXPECT_LT(CountLines(out), 6);
}

TEST(FaceSynthProgram, OneFileForTwoOutputsIsRefusedBeforeAnyWork) {
  const std::string dir = testing::TempDir() + "/synth_same";
  std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  std::string err;
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_SYNTH) + " --output " + dir + "/same.avi --truth " + dir +
                           "/same.avi --frames 3",
                       &err),
            2);
  EXPECT_EQ(err, "face-synth: error: --output and --truth are one file, " + dir +
                     "/same.avi (face-synth --help shows the usage)\n");
  EXPECT_FALSE(Exists(dir + "/same.avi"));
  // A cut at or past the end would do nothing.
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_SYNTH) + " -o " + dir + "/v.avi --truth " + dir +
                           "/t.jsonl --frames 3 --cut 3",
                       &err),
            2);
  EXPECT_FALSE(Exists(dir + "/v.avi"));
  // The truth to a full device: an error, and no video left either.
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_SYNTH) + " -o " + dir + "/v.avi --truth /dev/full --frames 3 "
                           "--size 64x48",
                       &err),
            1);
  EXPECT_NE(err.find("face-synth: error: cannot write /dev/full: No space left on device"), std::string::npos)
      << err;
  EXPECT_TRUE(IsCharacterDevice("/dev/full"));
  ASSERT_EQ(RunCommand("ls -A " + dir + " > " + dir + ".ls", &err), 0);
  std::ifstream ls(dir + ".ls");
  const std::string listing((std::istreambuf_iterator<char>(ls)), std::istreambuf_iterator<char>());
  EXPECT_EQ(listing, "");
}

// One prefix, never doubled ("face-synth: error: face-synth: ..."); a model
// name no model has is a usage error with the nearest name, as in dag-eval.
TEST(FaceSynthProgram, ModelMistakesAreOneLineWithOnePrefix) {
  const std::string dir = testing::TempDir() + "/synth_models";
  std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  const std::string run =
      std::string(DAG_FACE_SYNTH) + " -o " + dir + "/v.avi --truth " + dir + "/t.jsonl --frames 2 --model ";
  std::string err;
  EXPECT_EQ(RunCommand(run + "fcae", &err), 2);
  EXPECT_EQ(err.rfind("face-synth: error: --model fcae: no model 'fcae' is compiled in; did you mean 'face'?", 0), 0u)
      << err;
  EXPECT_EQ(RunCommand(run + "hand", &err), 1);
  EXPECT_EQ(err, "face-synth: error: the model has no landmark right_eye_outer\n");
  EXPECT_EQ(RunCommand(std::string(DAG_FACE_TRACKER) + " --input " + dir + "/none.avi --model fcae", &err), 1);
  EXPECT_EQ(RunCommand("ls -A " + dir + " > " + dir + ".ls", &err), 0);
  std::ifstream ls(dir + ".ls");
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(ls)), std::istreambuf_iterator<char>()), "");
}

}  // namespace
}  // namespace dag::face
