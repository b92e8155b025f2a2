#include "tracker.h"

#include <ceres/ceres.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>
#include <tuple>

#include "dag/ceres_model.h"
#include "dag/visibility.h"

#ifndef DAG_FACE_CASCADE_DIR
#define DAG_FACE_CASCADE_DIR "/usr/share/opencv4/haarcascades"
#endif

namespace dag::face {

std::string DefaultCascadeDir() { return DAG_FACE_CASCADE_DIR; }

double ThreadSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

namespace {

// Where the detector's box sits on a face: the six landmarks and the eye
// centres in box coordinates (0..1 across, 0..1 down), for
// haarcascade_frontalface_alt2 on the model's own renders (face-synth at the
// default shape, frontal; see tests/face/README.md for how they were measured).
struct BoxLayout {
  const char* name;
  double x, y;
  double weight;
};
constexpr BoxLayout kBoxLayout[] = {
    {"nose_tip", 0.50, 0.62, 0.5},        {"right_eye_outer", 0.22, 0.42, 0.5},
    {"left_eye_outer", 0.78, 0.42, 0.5},  {"mouth_right", 0.34, 0.82, 0.5},
    {"mouth_left", 0.66, 0.82, 0.5},      {"chin", 0.50, 1.10, 0.3},
};
// The eye centres (midpoints of the corners) in box coordinates.
constexpr double kEyeBoxX = 0.33, kEyeBoxY = 0.42;
// Width of the face the model's mask spans at the box's width, mm per box.
constexpr double kMaskWidthPerBox = 165.0;
// How much darker than its surroundings a nostril is at least, grey levels.
constexpr double kNostrilContrast = 12.0;
// An eye rim's edge is the outermost of at least this part of the strongest
// change along the normal.
constexpr double kEyeEdgeFraction = 0.5;
// An eye rim's corner: a node where the rim turns by more than this, degrees
// (at the eye corners its sides meet at 50-60 degrees in the image, a turn of
// 120-130; every other node of an eye's rim turns by less than 20).
constexpr double kEyeCornerTurnDeg = 60.0;
// The weight of a nostril's residual (per pixel; chosen on tools/face-bench's
// synthetic sequence at 36f15ea, 2 and 4 tried: 1.03 and 0.97 px then).
constexpr double kNostrilWeight = 4.0;
// How far a frame's search for a rim's edge reaches along its normal, pixels
// either side. (2, 3, 4 and 5 compared at 25a59eb: Megamind.avi's NME 0.085,
// 0.084, 0.082 and 0.082; face-synth's seeds 1-5 0.85, 0.78, 0.78 and 0.80 px
// on the mean, seeds 6-10 0.84 at both 3 and 4.)
constexpr double kTrackEdgeRadius = 4.0;
// Every frame, where the mouth's opening across a rim node is narrower than
// this (pixels, about the reach of a frame's edge search), its rim has no edge of
// its own to find: closed, it is the line where the lips meet (face-synth
// draws none there) and the edges in reach are the lips' outer borders;
// nearly closed, the search crosses the opening to the far lip, and the
// opening's centre no longer tells which way is in. (1.5, 2.5, 3, 3.5 and 4.5
// tried on tools/face-bench's seeds 1-5 at 25c7ab6: 3 and 3.5 best. With the
// reach at 4, 4 tried at 25a59eb: seeds 1-10 alike, Megamind.avi's NME 0.083
// for 0.082.)
constexpr double kClosedMouth = 3.0;
// The mouth rim's edge is the innermost step into darker of at least this
// part of the strongest along the normal: the opening's border, not the lips'
// outer border outside it (skin to lip, often the stronger). Every frame and
// at the acquisition alike: acquired on the strongest step instead, the
// mouth's rim sat on the lips' outer borders, and its misfit pulled the depth
// and the smiles (face-synth's seeds 1-10, 640x480: 1.01 pixels on the mean
// that way, 0.80 this way).
constexpr double kMouthEdgeFraction = 0.5;
// The prior of the acquisition's fit on the eyes' spacing (the distance of the
// eye centres less the mask's), mm: the spread of adults' interpupillary
// distance (standard deviation 3.8 mm, Dodgson 2004, "Variation and extrema of
// human interpupillary distance"). The other static parameters' prior is 0.2
// of their declared range (for eye_spacing that would be 2 mm, which held the
// eyes of face-synth's person, 2 mm further apart than the mask's, at -0.1 to
// 1.1 mm over its seeds 1-10; with 3.8 mm, 0.6 to 2.0).
constexpr double kEyeSpacingSigma = 3.8;
// What the acquisition holds at a start value (a new person's jaw) is free in
// its last round, with a prior this part of its declared range wide around
// the start: held to the end, face-synth's second person, whose jaw is open by
// 0.08, was acquired with it closed and the lower face long instead
// (face_height 1.08 for 1.05), which put the nostrils low and the nose 0.5 to
// 1.3 mm short. Free without the prior, the jaw opened by a tenth where it is
// closed (see FitToDetection). (0.02, 0.03 and 0.05 tried on face-synth's
// seeds 1-10: all alike.)
constexpr double kHeldRefineSigma = 0.03;

// Adds the time of its scope to *total, less what *exclude grew by meanwhile
// (the model's evaluations inside a solve count as model time only).
class Stopwatch {
 public:
  explicit Stopwatch(double* total, const double* exclude = nullptr)
      : total_(total), exclude_(exclude), start_(ThreadSeconds()),
        excluded_start_(exclude ? *exclude : 0.0) {}
  ~Stopwatch() {
    *total_ += ThreadSeconds() - start_ - (exclude_ ? *exclude_ - excluded_start_ : 0.0);
  }

 private:
  double* total_;
  const double* exclude_;
  double start_;
  double excluded_start_;
};

// r = weight * (|rot|^2 - 1): fixes the scale of the pose quaternion, which the
// model normalises (so the image alone leaves it free).
class QuaternionNorm : public ceres::CostFunction {
 public:
  QuaternionNorm(std::vector<int> offsets, int block_size, double weight)
      : offsets_(std::move(offsets)), weight_(weight) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(block_size);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* p = parameters[0];
    double s = 0;
    for (int o : offsets_) s += p[o] * p[o];
    residuals[0] = weight_ * (s - 1.0);
    if (jacobians && jacobians[0]) {
      std::fill(jacobians[0], jacobians[0] + parameter_block_sizes()[0], 0.0);
      for (int o : offsets_) jacobians[0][o] = 2.0 * weight_ * p[o];
    }
    return true;
  }

 private:
  std::vector<int> offsets_;
  double weight_;
};

// r = weight * n . (project(p) - target): the distance of a rim node from an
// image edge along the edge's normal (sliding along the edge costs nothing).
class EdgeResidual : public ceres::CostFunction {
 public:
  EdgeResidual(ModelEvaluationCache* cache, int node, const PinholeCamera& camera,
               const Eigen::Vector2d& normal, const Eigen::Vector2d& target, double weight)
      : inner_(cache, node, camera, target, weight), normal_(normal) {
    set_num_residuals(1);
    *mutable_parameter_block_sizes() = inner_.parameter_block_sizes();
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    constexpr int kMaxBlock = 64;
    double storage[3][2 * kMaxBlock];
    double* inner_jacobians[3] = {nullptr, nullptr, nullptr};
    if (sizes.size() > 3) return false;
    for (size_t b = 0; b < sizes.size(); ++b) {
      if (sizes[b] > kMaxBlock) return false;
      if (jacobians && jacobians[b]) inner_jacobians[b] = storage[b];
    }
    double r[2];
    if (!inner_.Evaluate(parameters, r, jacobians ? inner_jacobians : nullptr)) return false;
    residuals[0] = normal_.x() * r[0] + normal_.y() * r[1];
    for (size_t b = 0; b < sizes.size(); ++b) {
      if (!jacobians || !jacobians[b]) continue;
      for (int k = 0; k < sizes[b]; ++k) {
        jacobians[b][k] = normal_.x() * storage[b][k] + normal_.y() * storage[b][sizes[b] + k];
      }
    }
    return true;
  }

 private:
  ProjectionResidual inner_;
  Eigen::Vector2d normal_;
};

// The bilinear interpolation of a CV_32FC(C) image at (x, y); NAN (every
// channel) outside.
template <int C>
cv::Vec<double, C> Bilinear(const cv::Mat& image, double x, double y) {
  using Pixel = cv::Vec<float, C>;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.cols || y0 + 1 >= image.rows) return cv::Vec<double, C>::all(NAN);
  const double fx = x - x0, fy = y - y0;
  const Pixel* r0 = image.ptr<Pixel>(y0);
  const Pixel* r1 = image.ptr<Pixel>(y0 + 1);
  cv::Vec<double, C> v;
  for (int c = 0; c < C; ++c) {
    v[c] = (1 - fy) * ((1 - fx) * r0[x0][c] + fx * r0[x0 + 1][c]) + fy * ((1 - fx) * r1[x0][c] + fx * r1[x0 + 1][c]);
  }
  return v;
}

// A grey CV_32F image's value (the smoothed picture).
double Sample(const cv::Mat& image, double x, double y) { return Bilinear<1>(image, x, y)[0]; }

// Both channels of a CV_32FC2 image (the smoothed chroma).
cv::Vec2d SampleChroma(const cv::Mat& image, double x, double y) { return Bilinear<2>(image, x, y); }

}  // namespace

// The cache with the time of its model evaluations (once per solver point,
// through the evaluation callback) added to a counter: the tracker reports model
// evaluation apart from the rest of the solve.
class TimedCache final : public ModelEvaluationCache {
 public:
  TimedCache(const Model& model, const std::vector<double>& q, std::vector<int> nodes,
             double* seconds)
      : ModelEvaluationCache(model, q, std::move(nodes)), seconds_(seconds) {}
  void PrepareForEvaluation(bool evaluate_jacobians, bool new_evaluation_point) override {
    Stopwatch w(seconds_);
    ModelEvaluationCache::PrepareForEvaluation(evaluate_jacobians, new_evaluation_point);
  }

 private:
  double* seconds_;
};

FaceTracker::FaceTracker(const Model& model, TrackerOptions options)
    : model_(model),
      options_(std::move(options)),
      landmark_nodes_(TrackedLandmarkNodes(model)),
      q_(model.DefaultParams()) {
  const std::string face = options_.cascade_dir + "/haarcascade_frontalface_alt2.xml";
  const std::string eye = options_.cascade_dir + "/haarcascade_eye.xml";
  if (!face_cascade_.load(face)) throw std::runtime_error(face + ": cannot load the face cascade");
  if (!eye_cascade_.load(eye)) throw std::runtime_error(eye + ": cannot load the eye cascade");
  auto landmark = [&](const char* name) {
    const int l = model.FindLandmark(name);
    if (l < 0) throw std::invalid_argument(std::string("the model has no landmark ") + name);
    return model.landmarks()[l].node;
  };
  right_eye_inner_ = landmark("right_eye_inner");
  left_eye_inner_ = landmark("left_eye_inner");
  static_params_ = model.ParamsOfKind(ParamKind::kStatic);
  local_params_ = model.ParamsOfKind(ParamKind::kLocal);
  for (const char* name : {"rot[0]", "rot[1]", "rot[2]", "rot[3]", "t[0]", "t[1]", "t[2]"}) {
    if (model.FindParam(name) < 0) {
      throw std::invalid_argument(std::string("the model has no parameter ") + name);
    }
  }
  for (const char* name : {"rot[0]", "rot[1]", "rot[2]", "rot[3]"}) {
    rot_params_.push_back(model.FindParam(name));
  }
  const std::vector<double> neutral = Positions(model.DefaultParams());
  for (int n = 0; n < model.num_nodes(); ++n) neutral_y_.push_back(neutral[3 * n + 1]);
  // The points of the surface at the nostrils: seen from the front, the
  // front-most front-facing triangle over the place across and down.
  const int tip = landmark_nodes_[0];
  for (int s = 0; s < 2; ++s) {
    const Eigen::Vector2d at((s ? 1 : -1) * kNostrilX,
                             neutral[3 * tip + 1] - kNostrilBelowTip);
    double front = -HUGE_VAL;
    for (const Triangle& t : model.triangles()) {
      Eigen::Vector3d v[3];
      for (int k = 0; k < 3; ++k)
        v[k] = Eigen::Vector3d(neutral[3 * t[k]], neutral[3 * t[k] + 1],
                               neutral[3 * t[k] + 2]);
      const Eigen::Vector2d e1 = (v[1] - v[0]).head<2>(),
                            e2 = (v[2] - v[0]).head<2>(),
                            r = at - v[0].head<2>();
      const double det = e1.x() * e2.y() - e1.y() * e2.x();
      if (!(det > 1e-12)) continue;  // degenerate or facing away from the front
      const double b1 = (r.x() * e2.y() - r.y() * e2.x()) / det,
                   b2 = (e1.x() * r.y() - e1.y() * r.x()) / det;
      if (b1 < 0 || b2 < 0 || b1 + b2 > 1) continue;
      const double z = (1 - b1 - b2) * v[0].z() + b1 * v[1].z() + b2 * v[2].z();
      if (z > front) {
        front = z;
        nostrils_[s] =
            SurfacePoint{{{t[0], t[1], t[2]}}, {{1 - b1 - b2, b1, b2}}};
      }
    }
    if (!(front > -HUGE_VAL))
      throw std::invalid_argument(
          "the model's mask does not cover its nostrils");
  }
  FindRims();
}

FaceTracker::~FaceTracker() = default;

int FaceTracker::cache_preparations() const {
  return cache_preparations_ + (person_cache_ ? person_cache_->preparations() : 0);
}

std::vector<double> FaceTracker::Positions(const std::vector<double>& q) const {
  std::vector<double> positions(3 * model_.num_nodes());
  Stopwatch w(&times_.model);
  // While a person is tracked, their shape is prepared: only pose and
  // expression are evaluated.
  if (prepared_ && prepared_->prepared()) {
    bool same = true;
    for (size_t k = 0; k < static_params_.size(); ++k) {
      same = same && q[static_params_[k]] == prepared_->static_values()[k];
    }
    if (same) {
      model_.EvaluatePrepared(*prepared_, q.data(), positions.data(), nullptr);
      return positions;
    }
  }
  model_.Evaluate(q.data(), positions.data(), nullptr);
  return positions;
}

FrameRecord FaceTracker::Process(const cv::Mat& frame) {
  if (frame.empty() || frame.type() != CV_8UC3) {
    throw std::invalid_argument("FaceTracker::Process: wants a CV_8UC3 frame");
  }
  if (frame_ == 0) camera_ = VideoCamera(frame.cols, frame.rows, options_.fov_deg);
  if (frame.cols != camera_.width() || frame.rows != camera_.height()) {
    throw std::invalid_argument("FaceTracker::Process: the frame size changed");
  }
  info_ = FrameInfo();
  ++times_.frames;
  cv::Mat thumb;
  bool cut = false;
  {
    Stopwatch w(&times_.flow, &times_.model);
    std::swap(prev_gray_, gray_);  // the last frame's, kept for the lost face's look
    cv::cvtColor(frame, gray_, cv::COLOR_BGR2GRAY);
    cv::buildOpticalFlowPyramid(gray_, pyramid_, cv::Size(15, 15), 3);
    // The thumbnail from the pyramid's level 2 (a quarter across): an area
    // resize of the whole frame by a factor like 11.25 costs as much as the
    // pyramid itself.
    cv::resize(pyramid_[2 * 2], thumb, cv::Size(64, 48), 0, 0, cv::INTER_AREA);
    if (!prev_thumb_.empty()) {
      cv::Mat diff;
      cv::absdiff(thumb, prev_thumb_, diff);
      cut = cv::mean(diff)[0] > options_.cut_threshold;
    }
  }
  // A frame that loses the track says so; the tracker then looks for a face in
  // the same frame, and a track found there is reported from the next frame.
  bool lost_now = false;
  const bool was_tracking = tracking_;
  if (tracking_ && cut) {
    tracking_ = false;
    lost_now = true;
    info_.event = "cut";
  } else if (tracking_) {
    if (!Track(gray_)) {
      tracking_ = false;
      lost_now = true;
    }
  }
  if (was_tracking && !tracking_) {
    lost_box_ = ExpectedDetection(q_);  // the last frame's solution
    lost_frame_ = frame_;
    lost_look_ = Look(prev_gray_, lost_box_);
    lost_at_cut_ = cut;
  }
  if (!tracking_) {
    tracking_ = Acquire(gray_, frame);
    if (tracking_ && !lost_now) info_.event = "acquired";
  }
  prev_thumb_ = thumb;
  prev_pyramid_.swap(pyramid_);

  FrameRecord record;
  record.frame = frame_++;
  record.tracking = tracking_ && !lost_now;
  if (record.tracking) {
    const std::vector<double> positions = Positions(q_);
    DescribeFace(model_, camera_, q_, positions.data(), &record);
  } else {
    for (int i = 0; i < model_.num_params(); ++i) {
      record.params.emplace_back(model_.param(i).name, q_[i]);
    }
  }
  return record;
}

bool FaceTracker::Detect(const cv::Mat& gray, const cv::Rect& roi, Box* face, double min_width,
                         double max_width) {
  Stopwatch w(&times_.detect, &times_.model);
  ++times_.detections;
  info_.detector_ran = true;
  // Half size is plenty for faces over 48 pixels and four times faster.
  const double scale = 0.5;
  cv::Mat small;
  cv::resize(gray(roi), small, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::equalizeHist(small, small);
  std::vector<cv::Rect> faces;
  // Only the scales asked for: a check of a track knows the face's size.
  const int lo = std::max(24, static_cast<int>(min_width * scale));
  const cv::Size largest = max_width > 0 ? cv::Size(static_cast<int>(max_width * scale),
                                                    static_cast<int>(max_width * scale))
                                         : cv::Size();
  face_cascade_.detectMultiScale(small, faces, 1.1, 3, cv::CASCADE_SCALE_IMAGE, cv::Size(lo, lo),
                                 largest);
  if (faces.empty()) return false;
  // The largest; equal ones by place, so the choice never depends on the order
  // the detector's threads found them in.
  const cv::Rect best = *std::max_element(faces.begin(), faces.end(), [](const cv::Rect& a, const cv::Rect& b) {
    return std::make_tuple(a.area(), -a.y, -a.x) < std::make_tuple(b.area(), -b.y, -b.x);
  });
  face->x = roi.x + best.x / scale;
  face->y = roi.y + best.y / scale;
  face->w = best.width / scale;
  face->h = best.height / scale;
  return true;
}

std::vector<cv::Point2d> FaceTracker::FindEyes(const cv::Mat& gray, const Box& face) {
  Stopwatch w(&times_.detect, &times_.model);
  std::vector<cv::Point2d> eyes;
  // One in each upper quarter of the box, at full resolution.
  const cv::Rect upper = cv::Rect(cv::Point(static_cast<int>(face.x), static_cast<int>(face.y + 0.15 * face.h)),
                                  cv::Size(static_cast<int>(face.w), static_cast<int>(0.45 * face.h))) &
                         cv::Rect(0, 0, gray.cols, gray.rows);
  if (upper.area() <= 0) return eyes;
  std::vector<cv::Rect> found;
  const int min_eye = std::max(8, static_cast<int>(face.w / 8));
  eye_cascade_.detectMultiScale(gray(upper), found, 1.1, 3, cv::CASCADE_SCALE_IMAGE,
                                cv::Size(min_eye, min_eye),
                                cv::Size(static_cast<int>(face.w / 2.5), static_cast<int>(face.w / 2.5)));
  cv::Point2d side[2];
  double best_size[2] = {0, 0};
  for (const cv::Rect& e : found) {
    const cv::Point2d c(upper.x + e.x + e.width / 2.0, upper.y + e.y + e.height / 2.0);
    const double u = (c.x - face.x) / face.w;
    const int s = u < 0.5 ? 0 : 1;  // 0: the image's left, the subject's right
    if (std::fabs(u - (s ? 1 - kEyeBoxX : kEyeBoxX)) > 0.14) continue;
    if (e.width > best_size[s] || (e.width == best_size[s] && c.x < side[s].x)) {
      best_size[s] = e.width;
      side[s] = c;
    }
  }
  if (best_size[0] > 0 && best_size[1] > 0) {
    eyes.push_back(side[0]);
    eyes.push_back(side[1]);
  }
  return eyes;
}

bool FaceTracker::Acquire(const cv::Mat& gray, const cv::Mat& colour) {
  Box face;
  if (!Detect(gray, cv::Rect(0, 0, gray.cols, gray.rows), &face)) return false;
  // The same person as the one whose track was lost, when found soon at the
  // size they had: without a cut between (they were covered, turned away or
  // left the picture) anywhere, after a cut only where they were and looking
  // alike. Their shape is kept, and the fit is of pose and expression.
  bool same_person = false;
  const double ratio = lost_box_.w > 0 ? face.w / lost_box_.w : 0.0;
  // (The detector's box and the one the model implies differ in size by up
  // to a third: the range the track's check searches, Verify.)
  if (prepared_ && frame_ - lost_frame_ <= options_.same_person_frames && ratio > 0.7 && ratio < 1.45) {
    if (!lost_at_cut_) {
      same_person = true;
    } else {
      const double shift = std::hypot(face.x + face.w / 2 - lost_box_.x - lost_box_.w / 2,
                                      face.y + face.h / 2 - lost_box_.y - lost_box_.h / 2);
      const cv::Mat look = Look(gray, face);
      if (shift < 0.25 * lost_box_.w && !look.empty() && !lost_look_.empty()) {
        cv::Mat score;
        cv::matchTemplate(look, lost_look_, score, cv::TM_CCOEFF_NORMED);
        same_person = score.at<float>(0, 0) > options_.same_person_similarity;
      }
    }
  }
  FitToDetection(gray, face, FindEyes(gray, face), /*fit_static=*/!same_person, colour);
  features_.clear();
  AttachFeatures(gray);
  since_verify_ = 0;
  return static_cast<int>(features_.size()) >= options_.min_inliers;
}

cv::Mat FaceTracker::Look(const cv::Mat& gray, const Box& box) const {
  // The box's middle (eyes, nose, mouth; not the hair or the background).
  const cv::Rect r = cv::Rect(static_cast<int>(box.x + 0.15 * box.w), static_cast<int>(box.y + 0.2 * box.h),
                              static_cast<int>(0.7 * box.w), static_cast<int>(0.75 * box.h)) &
                     cv::Rect(0, 0, gray.cols, gray.rows);
  if (gray.empty() || r.width < 8 || r.height < 8) return cv::Mat();
  cv::Mat look;
  cv::resize(gray(r), look, cv::Size(24, 24), 0, 0, cv::INTER_AREA);
  return look;
}

void FaceTracker::Smooth(const cv::Mat& gray, const cv::Rect& roi) {
  if (smooth_.size() != gray.size()) smooth_.create(gray.size(), CV_32F);
  const cv::Rect r = roi & cv::Rect(0, 0, gray.cols, gray.rows);
  if (r.area() <= 0) return;
  cv::Mat window;
  gray(r).convertTo(window, CV_32F);
  cv::GaussianBlur(window, smooth_(r), cv::Size(0, 0), 1.0);
}

void FaceTracker::SmoothChroma(const cv::Mat& colour, const cv::Rect& roi) {
  chroma_valid_ = false;
  if (colour.empty() || colour.type() != CV_8UC3) return;
  if (chroma_.size() != colour.size()) chroma_.create(colour.size(), CV_32FC2);
  const cv::Rect r = roi & cv::Rect(0, 0, colour.cols, colour.rows);
  if (r.area() <= 0) return;
  cv::Mat window(r.size(), CV_32FC2);
  for (int y = 0; y < r.height; ++y) {
    const cv::Vec3b* in = colour.ptr<cv::Vec3b>(r.y + y) + r.x;
    cv::Vec2f* out = window.ptr<cv::Vec2f>(y);
    for (int x = 0; x < r.width; ++x) {
      out[x] = cv::Vec2f(static_cast<float>(in[x][2]) - in[x][1], static_cast<float>(in[x][0]) - in[x][1]);
    }
  }
  cv::GaussianBlur(window, chroma_(r), cv::Size(0, 0), 1.0);
  chroma_valid_ = true;
}

void FaceTracker::AddCommonTerms(ModelEvaluationCache* cache, ceres::Problem* problem) {
  std::vector<int> offsets;
  for (int p : rot_params_) offsets.push_back(cache->OffsetOfParam(p));
  problem->AddResidualBlock(
      new QuaternionNorm(offsets, cache->block_sizes()[cache->BlockOfParam(rot_params_[0])], 10.0),
      nullptr, cache->block(ParamKind::kGlobal));
}

std::vector<double> FaceTracker::FitRounds(const AcquisitionTargets& t, std::vector<double> q, bool fit_static,
                                           const std::vector<int>& hold_first, const std::vector<int>& hold_until_last) {
  // Round 0: the detector's box alone, the expressions and `hold_first` held
  // at their start; then the rims' edges, searched in ever narrower bands (an
  // ICP), with the box as a weak anchor, `hold_until_last` still held but in
  // the last round (see kHeldRefineSigma).
  const double radii[] = {0.0, 0.07 * t.face.w, 0.035 * t.face.w, 0.018 * t.face.w};
  for (double radius : radii) {
    if (radius > 0 && options_.edge_weight <= 0) break;
    Stopwatch w(&times_.solve, &times_.model);
    std::vector<EdgeTarget> edges;
    if (radius > 0) edges = FindEdges(smooth_, q, std::max(2.0, radius), nullptr, /*skin_border=*/true);
    TimedCache cache(model_, q, t.nodes, &times_.model);
    ceres::Problem::Options problem_options;
    problem_options.evaluation_callback = &cache;
    ceres::Problem problem(problem_options);
    cache.AddParameterBlocks(&problem);
    // `hold_until_last` in the last round: free, near where they were held.
    const bool last = radius == radii[std::size(radii) - 1];
    std::vector<int> held, near;
    (last ? near : held) = hold_until_last;
    // The expressions once the edges are in: a face may be found smiling or
    // with the mouth open.
    if (radius == 0 || options_.acquire_expression_sigma <= 0) {
      held.insert(held.end(), local_params_.begin(), local_params_.end());
    } else {
      AddPriorFromModel(&problem, &cache, ParamKind::kLocal, options_.acquire_expression_sigma);
    }
    if (!fit_static) {
      cache.HoldKindConstant(&problem, ParamKind::kStatic);
    } else if (radius == 0) {
      held.insert(held.end(), hold_first.begin(), hold_first.end());
    }
    std::sort(held.begin(), held.end());
    held.erase(std::unique(held.begin(), held.end()), held.end());
    if (!held.empty()) cache.HoldParamsConstant(&problem, held);
    if (!near.empty()) {
      std::vector<double> at, sigmas;
      for (int p : near) {
        at.push_back(q[p]);
        sigmas.push_back(kHeldRefineSigma * (model_.param(p).upper - model_.param(p).lower));
      }
      problem.AddResidualBlock(new ParameterPrior(cache, near, at, sigmas), nullptr, cache.blocks());
    }
    // Once the edges are in, the box only keeps the fit from wandering: its
    // layout is the generic mask's, not this person's.
    const double anchor = radius > 0 ? 0.1 : 1.0;
    for (size_t i = 0; i < t.points.size(); ++i) {
      problem.AddResidualBlock(
          new ProjectionResidual(&cache, t.points[i], camera_, t.targets[i], anchor * t.weights[i]), nullptr,
          cache.blocks());
    }
    for (const EdgeTarget& e : edges) {
      problem.AddResidualBlock(new EdgeResidual(&cache, e.node, camera_, e.normal, e.target, 1.0 / 1.5),
                               new ceres::CauchyLoss(1.0), cache.blocks());
    }
    // The nostrils, for the length of the nose (the rims say nothing of it):
    // where both are found.
    std::vector<Eigen::Vector2d> nostrils;
    if (radius > 0 && fit_static &&
        FindNostrils(smooth_, q, std::max(3.0, radius), &nostrils)) {
      for (int s = 0; s < 2; ++s) {
        problem.AddResidualBlock(
            new ProjectionResidual(&cache, nostrils_[s], camera_, nostrils[s],
                                   kNostrilWeight),
            new ceres::CauchyLoss(1.0), cache.blocks());
      }
    }
    // The static shape's prior: 0.2 of each declared range wide, the eyes'
    // spacing by kEyeSpacingSigma.
    if (fit_static) {
      AddPriorFromModel(&problem, &cache, ParamKind::kStatic, 0.2,
                        {{model_.FindParam("eye_spacing"), kEyeSpacingSigma}});
    }
    // Roughly frontal: the box says little about the turn of the head.
    std::vector<int> turn(rot_params_.begin() + 1, rot_params_.end());
    problem.AddResidualBlock(new ParameterPrior(cache, turn, {0, 0, 0}, {0.15, 0.15, 0.15}), nullptr,
                             cache.blocks());
    AddCommonTerms(&cache, &problem);
    SetBoundsFromModel(&problem, cache);
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.max_num_iterations = 30;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    ++times_.solves;
    times_.iterations += static_cast<long>(summary.iterations.size());
    q = cache.Params();
  }
  return q;
}

double FaceTracker::EdgeMisfit(const std::vector<double>& q) const {
  constexpr double kRadius = 3.0;
  int considered = 0;
  const std::vector<EdgeTarget> edges = FindEdges(smooth_, q, kRadius, &considered, /*skin_border=*/true);
  if (considered == 0) return HUGE_VAL;
  double sum = (considered - static_cast<double>(edges.size())) * kRadius * kRadius;
  for (const EdgeTarget& e : edges) sum += std::min(e.offset * e.offset, kRadius * kRadius);
  return sum / considered;
}

void FaceTracker::FitToDetection(const cv::Mat& gray, const Box& face,
                                 const std::vector<cv::Point2d>& eyes, bool fit_static,
                                 const cv::Mat& colour) {
  // Start frontal, at the depth where the mask is as wide as the box.
  std::vector<double> q = model_.DefaultParams();
  if (!fit_static) {
    for (int p : static_params_) q[p] = q_[p];
  }
  const double depth = camera_.fx() * kMaskWidthPerBox / face.w;
  const Eigen::Vector3d centre =
      camera_.Unproject(Eigen::Vector2d(face.x + 0.5 * face.w, face.y + 0.5 * face.h), depth);
  q[model_.FindParam("t[0]")] = centre.x();
  q[model_.FindParam("t[1]")] = centre.y() + 25.0;  // the box centre is below the eyes
  q[model_.FindParam("t[2]")] = centre.z();

  std::vector<SurfacePoint> points;
  std::vector<Eigen::Vector2d> targets;
  std::vector<double> weights;
  // Residuals in units of their uncertainty: the layout's is a few per cent of
  // the box, an edge's a pixel or two.
  const double unit = 0.04 * face.w;
  for (const BoxLayout& l : kBoxLayout) {
    const int k = static_cast<int>(std::find_if(std::begin(kTrackedLandmarks), std::end(kTrackedLandmarks),
                                                [&](const char* n) { return std::string(n) == l.name; }) -
                                   std::begin(kTrackedLandmarks));
    points.push_back(SurfacePoint::Node(landmark_nodes_[k]));
    targets.emplace_back(face.x + l.x * face.w, face.y + l.y * face.h);
    weights.push_back(l.weight / unit);
  }
  const int outer[2] = {landmark_nodes_[1], landmark_nodes_[2]};
  const int inner[2] = {right_eye_inner_, left_eye_inner_};
  for (int s = 0; s < 2; ++s) {
    const Eigen::Vector2d target =
        eyes.size() == 2 ? Eigen::Vector2d(eyes[s].x, eyes[s].y)
                         : Eigen::Vector2d(face.x + (s ? 1 - kEyeBoxX : kEyeBoxX) * face.w,
                                           face.y + kEyeBoxY * face.h);
    points.push_back(SurfacePoint{{{outer[s], inner[s], inner[s]}}, {{0.5, 0.5, 0.0}}});
    targets.push_back(target);
    weights.push_back((eyes.size() == 2 ? 2.0 : 0.5) / unit);
  }
  std::vector<int> nodes;
  for (const SurfacePoint& p : points) nodes.insert(nodes.end(), p.nodes.begin(), p.nodes.end());
  for (const Rim& rim : rims_) nodes.insert(nodes.end(), rim.nodes.begin(), rim.nodes.end());
  for (const SurfacePoint& p : nostrils_)
    nodes.insert(nodes.end(), p.nodes.begin(), p.nodes.end());
  std::sort(nodes.begin(), nodes.end());
  nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());

  chroma_valid_ = false;
  if (options_.edge_weight > 0) {
    const cv::Rect around(static_cast<int>(face.x - 0.4 * face.w), static_cast<int>(face.y - 0.5 * face.h),
                          static_cast<int>(1.8 * face.w), static_cast<int>(2.0 * face.h));
    Smooth(gray, around);
    // The outline's edges also in colour: where the background is as bright
    // as the shaded skin at the chin or jaw, only the colour tells them apart
    // (and in grey the shading's own edge, inside the face, takes the rim).
    SmoothChroma(colour, around);
  }
  const AcquisitionTargets t{face, points, targets, weights, nodes};
  // What a box and one picture say least about is started from several
  // values, and the fit whose rims sit closest to the image's edges is kept.
  // A known person, whose shape is kept: the opening of the jaw (from the
  // centres of equal parts of its range, then free). A new person: the height
  // of the lower face (the same way; faces differ most in it, and the cartoon
  // faces of Megamind.avi are a third shorter below the eyes than the mask),
  // each with the jaw closed and half open, held: in one picture an open jaw
  // and a long lower face both lower the chin, and a fit free in both finds
  // the jaw open by some tenth, which then stays all the track. (In the last
  // round the jaw may move a few hundredths from its start: kHeldRefineSigma.)
  const int height = model_.FindParam("face_height");
  const int jaw = model_.FindParam("jaw");
  auto usable = [&](int p) {
    return p >= 0 && model_.param(p).has_lower() && model_.param(p).has_upper();
  };
  auto centres = [&](int p) {
    const ParamInfo& range = model_.param(p);
    std::vector<double> v;
    for (int k = 0; k < options_.acquisition_starts; ++k) {
      v.push_back(range.lower + (k + 0.5) * (range.upper - range.lower) / options_.acquisition_starts);
    }
    return v;
  };
  struct Start {
    std::vector<std::pair<int, double>> values;
    std::vector<int> hold_first, hold_until_last;
  };
  std::vector<Start> starts;
  if (options_.edge_weight > 0 && options_.acquisition_starts > 0 && usable(height) && usable(jaw)) {
    if (fit_static) {
      const ParamInfo& j = model_.param(jaw);
      for (double h : centres(height)) {
        for (double opening : {j.lower, 0.5 * (j.lower + j.upper)}) {
          starts.push_back({{{height, h}, {jaw, opening}}, {height}, {jaw}});
        }
      }
    } else {
      for (double opening : centres(jaw)) starts.push_back({{{jaw, opening}}, {}, {}});
    }
  }
  if (starts.empty()) {
    q = FitRounds(t, q, fit_static, {}, {});
  } else {
    double best = HUGE_VAL;
    std::vector<double> best_q = q;
    for (const Start& start : starts) {
      std::vector<double> from = q;
      for (const auto& [p, v] : start.values) from[p] = v;
      std::vector<double> fitted = FitRounds(t, from, fit_static, start.hold_first, start.hold_until_last);
      const double misfit = EdgeMisfit(fitted);
      if (misfit < best) {
        best = misfit;
        best_q.swap(fitted);
      }
    }
    q = best_q;
  }
  chroma_valid_ = false;  // this frame's, for this fit only
  q_ = q;
  if (fit_static || !prepared_) {
    // A new person: their shape is prepared once and held from now on.
    if (!prepared_) prepared_ = model_.NewPreparedState();
    {
      Stopwatch w(&times_.model);
      model_.Prepare(q_.data(), prepared_.get());
    }
    ++preparations_;
    if (person_cache_) cache_preparations_ += person_cache_->preparations();
    person_cache_.reset();
  }
}

void FaceTracker::AttachFeatures(const cv::Mat& gray) {
  Stopwatch w(&times_.flow, &times_.model);
  const std::vector<double> positions = Positions(q_);
  const Mesh mesh = MeshFromPositions(model_, positions.data());
  // The window of the picture the face covers.
  double x0 = HUGE_VAL, y0 = HUGE_VAL, x1 = -HUGE_VAL, y1 = -HUGE_VAL;
  std::vector<Eigen::Vector2d> pixel(mesh.vertices.size());
  std::vector<char> projected(mesh.vertices.size(), 0);
  for (size_t n = 0; n < mesh.vertices.size(); ++n) {
    if (!camera_.Project(mesh.vertices[n], &pixel[n])) continue;
    projected[n] = 1;
    x0 = std::min(x0, pixel[n].x());
    y0 = std::min(y0, pixel[n].y());
    x1 = std::max(x1, pixel[n].x());
    y1 = std::max(y1, pixel[n].y());
  }
  const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0))),
                                cv::Point(static_cast<int>(std::ceil(x1)) + 1, static_cast<int>(std::ceil(y1)) + 1)) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
  if (roi.width < 8 || roi.height < 8) return;
  // Where new features may go: on front-facing triangles, away from the mask's
  // rim (whose neighbourhood may be hair or background) and from the features
  // there are.
  cv::Mat mask(roi.size(), CV_8UC1, cv::Scalar(0));
  const Eigen::Vector3d eye = camera_.Center();
  for (const Triangle& t : mesh.triangles) {
    if (!projected[t[0]] || !projected[t[1]] || !projected[t[2]]) continue;
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d normal = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    const Eigen::Vector3d view = (eye - a).normalized();
    if (normal.normalized().dot(view) < 0.35) continue;  // back-facing or grazing
    cv::Point corners[3];
    for (int k = 0; k < 3; ++k) {
      corners[k] = cv::Point(static_cast<int>(std::lround(pixel[t[k]].x() - roi.x)),
                             static_cast<int>(std::lround(pixel[t[k]].y() - roi.y)));
    }
    cv::fillConvexPoly(mask, corners, 3, cv::Scalar(255));
  }
  const int rim = std::max(2, static_cast<int>(0.04 * roi.width));
  cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * rim + 1, 2 * rim + 1)));
  const int spacing = std::max(4, static_cast<int>(roi.width / 22));
  for (const Feature& f : features_) {
    cv::circle(mask, cv::Point(static_cast<int>(f.pixel.x) - roi.x, static_cast<int>(f.pixel.y) - roi.y),
               spacing, cv::Scalar(0), cv::FILLED);
  }
  const int wanted = options_.max_features - static_cast<int>(features_.size());
  if (wanted <= 0) return;
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray(roi), corners, wanted, 0.01, spacing, mask, 5);
  if (corners.empty()) return;
  const PinholeCamera crop = CropCamera(camera_, roi.x, roi.y, roi.width, roi.height);
  std::vector<Eigen::Vector2d> at;
  for (const cv::Point2f& c : corners) at.emplace_back(c.x, c.y);
  const std::vector<std::optional<SurfacePoint>> picked = PickSurfacePoints(crop, mesh, at);
  for (size_t i = 0; i < corners.size(); ++i) {
    if (!picked[i]) continue;
    features_.push_back({*picked[i], cv::Point2f(corners[i].x + roi.x, corners[i].y + roi.y)});
  }
}

bool FaceTracker::Track(const cv::Mat& gray) {
  // Flow, forward and back: a feature must come back to where it started.
  const size_t before = features_.size();
  {
    Stopwatch w(&times_.flow, &times_.model);
    if (before == 0) {
      info_.event = "occluded";
      return false;
    }
    std::vector<cv::Point2f> from, to, back;
    for (const Feature& f : features_) from.push_back(f.pixel);
    std::vector<uchar> status, status_back;
    std::vector<float> error;
    const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
    cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid_, from, to, status, error, cv::Size(15, 15), 3, stop);
    cv::calcOpticalFlowPyrLK(pyramid_, prev_pyramid_, to, back, status_back, error, cv::Size(15, 15), 3,
                             stop);
    std::vector<Feature> kept;
    for (size_t i = 0; i < before; ++i) {
      if (!status[i] || !status_back[i]) continue;
      if (cv::norm(back[i] - from[i]) > 0.7) continue;
      if (!camera_.InImage(Eigen::Vector2d(to[i].x, to[i].y))) continue;
      kept.push_back({features_[i].point, to[i]});
    }
    features_.swap(kept);
  }
  info_.features = static_cast<int>(features_.size());
  if (features_.size() < options_.min_flow_survival * before ||
      static_cast<int>(features_.size()) < options_.min_inliers) {
    info_.event = "occluded";
    return false;
  }
  std::vector<double> q = q_;
  Solve(&q, &info_.iterations);
  // Which features the solution explains.
  const std::vector<double> positions = Positions(q);
  const Mesh mesh = MeshFromPositions(model_, positions.data());
  std::vector<Feature> inliers;
  double sum2 = 0;
  for (const Feature& f : features_) {
    Eigen::Vector2d p;
    if (!camera_.Project(f.point.At(mesh), &p)) continue;
    const double r = (p - Eigen::Vector2d(f.pixel.x, f.pixel.y)).norm();
    if (r > options_.inlier_px) continue;
    sum2 += r * r;
    inliers.push_back(f);
  }
  info_.inliers = static_cast<int>(inliers.size());
  info_.rms_px = inliers.empty() ? 0 : std::sqrt(sum2 / inliers.size());
  if (info_.inliers < options_.min_inliers ||
      info_.inliers < options_.min_inlier_fraction * features_.size()) {
    info_.event = "bad solve";
    return false;
  }
  features_.swap(inliers);
  q_ = q;
  // Still in the picture?
  const std::vector<Eigen::Vector2d> marks = ProjectNodes(camera_, positions.data(), landmark_nodes_);
  int inside = 0;
  for (const Eigen::Vector2d& m : marks) inside += m.allFinite() && camera_.InImage(m);
  if (inside < 4) {
    info_.event = "left the picture";
    return false;
  }
  if (static_cast<int>(features_.size()) < options_.min_features) AttachFeatures(gray);
  if (++since_verify_ >= options_.verify_interval) {
    since_verify_ = 0;
    Verify(gray);
  }
  return true;
}

void FaceTracker::Solve(std::vector<double>* q, int* iterations) {
  std::vector<EdgeTarget> edges;
  if (options_.edge_weight > 0) {
    const Box box = ExpectedDetection(*q);
    Smooth(gray_, cv::Rect(static_cast<int>(box.x - 0.4 * box.w), static_cast<int>(box.y - 0.5 * box.h),
                           static_cast<int>(1.8 * box.w), static_cast<int>(2.0 * box.h)));
    Stopwatch w(&times_.flow, &times_.model);
    edges = FindEdges(smooth_, *q, kTrackEdgeRadius);
  }
  std::vector<int> nodes;
  for (const EdgeTarget& e : edges) nodes.push_back(e.node);
  for (const Feature& f : features_) {
    for (int k = 0; k < 3; ++k) {
      if (f.point.weights[k] != 0.0) nodes.push_back(f.point.nodes[k]);
    }
  }
  std::sort(nodes.begin(), nodes.end());
  nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
  Stopwatch w(&times_.solve, &times_.model);
  // One cache per person: its static block never changes, so the model's
  // shape stage is prepared once, at the person's first solve.
  if (!person_cache_) {
    person_cache_ = std::make_unique<TimedCache>(model_, *q, nodes, &times_.model);
  } else {
    person_cache_->SetParams(*q);
    person_cache_->SetNodes(nodes);
  }
  ModelEvaluationCache& cache = *person_cache_;
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem problem(problem_options);
  cache.AddParameterBlocks(&problem);
  cache.HoldKindConstant(&problem, ParamKind::kStatic);
  for (const Feature& f : features_) {
    problem.AddResidualBlock(
        new ProjectionResidual(&cache, f.point, camera_, Eigen::Vector2d(f.pixel.x, f.pixel.y)),
        new ceres::CauchyLoss(options_.robust_px), cache.blocks());
  }
  for (const EdgeTarget& e : edges) {
    problem.AddResidualBlock(
        new EdgeResidual(&cache, e.node, camera_, e.normal, e.target, options_.edge_weight),
        new ceres::CauchyLoss(options_.robust_px), cache.blocks());
  }
  AddPriorFromModel(&problem, &cache, ParamKind::kLocal, 0.5);
  std::vector<double> last, sigmas;
  for (int p : local_params_) {
    last.push_back((*q)[p]);
    sigmas.push_back(options_.expression_sigma);
  }
  if (!local_params_.empty()) {
    problem.AddResidualBlock(new ParameterPrior(cache, local_params_, last, sigmas), nullptr,
                             cache.blocks());
  }
  AddCommonTerms(&cache, &problem);
  SetBoundsFromModel(&problem, cache);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options_.max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  solver.function_tolerance = 1e-4;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  ++times_.solves;
  *iterations = static_cast<int>(summary.iterations.size());
  times_.iterations += *iterations;
  *q = cache.Params();
}

FaceTracker::Box FaceTracker::ExpectedDetection(const std::vector<double>& q) const {
  // The box (x, y, s, s) whose layout best matches the landmarks at q: least
  // squares in x and y separately.
  const std::vector<double> positions = Positions(q);
  const std::vector<Eigen::Vector2d> marks = ProjectNodes(camera_, positions.data(), landmark_nodes_);
  double su = 0, suu = 0, sx = 0, sux = 0, sv = 0, svv = 0, sy = 0, svy = 0;
  int n = 0;
  for (size_t k = 0; k < marks.size(); ++k) {
    if (!marks[k].allFinite()) continue;
    const BoxLayout& l = kBoxLayout[k];
    su += l.x, suu += l.x * l.x, sx += marks[k].x(), sux += l.x * marks[k].x();
    sv += l.y, svv += l.y * l.y, sy += marks[k].y(), svy += l.y * marks[k].y();
    ++n;
  }
  Box box;
  if (n < 3) return box;
  // x = bx + s u, y = by + s v with one s: solve the 3x3 normal equations.
  Eigen::Matrix3d A;
  A << n, 0, su, 0, n, sv, su, sv, suu + svv;
  const Eigen::Vector3d b(sx, sy, sux + svy);
  const Eigen::Vector3d s = A.ldlt().solve(b);
  box.x = s[0];
  box.y = s[1];
  box.w = box.h = s[2];
  return box;
}

void FaceTracker::Verify(const cv::Mat& gray) {
  const Box expected = ExpectedDetection(q_);
  if (!(expected.w > 0)) return;
  const cv::Rect roi =
      cv::Rect(static_cast<int>(expected.x - 0.35 * expected.w), static_cast<int>(expected.y - 0.35 * expected.h),
               static_cast<int>(1.7 * expected.w), static_cast<int>(1.7 * expected.h)) &
      cv::Rect(0, 0, gray.cols, gray.rows);
  if (roi.width < 48 || roi.height < 48) return;
  Box found;
  if (!Detect(gray, roi, &found, 0.7 * expected.w, 1.45 * expected.w)) return;
  const double shift = std::hypot(found.x + found.w / 2 - expected.x - expected.w / 2,
                                  found.y + found.h / 2 - expected.y - expected.h / 2);
  const double ratio = found.w / expected.w;
  if (shift > 0.25 * expected.w || ratio < 0.75 || ratio > 1.33) {
    // The track has drifted from the face: fit again, the person's shape kept.
    FitToDetection(gray, found, FindEyes(gray, found), /*fit_static=*/false);
    features_.clear();
    AttachFeatures(gray);
    info_.event = "re-fitted";
  }
}

bool FaceTracker::FindNostrils(const cv::Mat& smooth,
                               const std::vector<double>& q, double radius,
                               std::vector<Eigen::Vector2d>* found) const {
  found->clear();
  const std::vector<double> positions = Positions(q);
  const Mesh mesh = MeshFromPositions(model_, positions.data());
  const int h = static_cast<int>(std::ceil(radius));
  for (const SurfacePoint& nostril : nostrils_) {
    Eigen::Vector2d p;
    if (!camera_.Project(nostril.At(mesh), &p)) return false;
    const int cx = static_cast<int>(std::lround(p.x())),
              cy = static_cast<int>(std::lround(p.y()));
    if (cx - h - 1 < 0 || cy - h - 1 < 0 || cx + h + 1 >= smooth.cols ||
        cy + h + 1 >= smooth.rows)
      return false;
    // The darkest point of the window, inside it (not on its border) and
    // darker than the border's mean by a margin: a nostril, not a blotch.
    int bx = cx, by = cy;
    double lowest = HUGE_VAL, ring = 0;
    int ring_count = 0;
    for (int y = cy - h; y <= cy + h; ++y) {
      for (int x = cx - h; x <= cx + h; ++x) {
        const double v = smooth.at<float>(y, x);
        if (std::abs(x - cx) == h || std::abs(y - cy) == h)
          ring += v, ++ring_count;
        if (v < lowest) lowest = v, bx = x, by = y;
      }
    }
    ring /= ring_count;
    if (std::abs(bx - cx) == h || std::abs(by - cy) == h) return false;
    if (!(ring - lowest >= kNostrilContrast)) return false;
    // Sub-pixel: the vertex of a parabola through the minimum and its
    // neighbours.
    auto vertex = [](double a, double b, double c) {
      const double d = a - 2 * b + c;
      return d > 0 ? std::clamp(0.5 * (a - c) / d, -0.5, 0.5) : 0.0;
    };
    const double dx = vertex(smooth.at<float>(by, bx - 1), lowest,
                             smooth.at<float>(by, bx + 1));
    const double dy = vertex(smooth.at<float>(by - 1, bx), lowest,
                             smooth.at<float>(by + 1, bx));
    found->emplace_back(bx + dx, by + dy);
  }
  return true;
}

void FaceTracker::FindRims() {
  // Directed boundary edges: an edge of one triangle only, in its direction.
  std::map<std::pair<int, int>, int> uses;
  for (const Triangle& t : model_.triangles()) {
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::map<int, int> next;
  for (const Triangle& t : model_.triangles()) {
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      if (uses[{std::min(a, b), std::max(a, b)}] == 1) next[a] = b;
    }
  }
  std::set<int> seen;
  for (const auto& [start, unused] : next) {
    if (seen.count(start)) continue;
    Rim rim;
    int n = start;
    while (!seen.count(n) && next.count(n)) {
      seen.insert(n);
      rim.nodes.push_back(n);
      n = next[n];
    }
    if (rim.nodes.size() >= 6) rims_.push_back(std::move(rim));
  }
  if (rims_.empty()) return;
  auto largest = std::max_element(rims_.begin(), rims_.end(), [](const Rim& a, const Rim& b) {
    return a.nodes.size() < b.nodes.size();
  });
  largest->outline = true;
  largest->polarity = +1;
  const int mouth = landmark_nodes_[3];
  for (Rim& rim : rims_) {
    if (std::find(rim.nodes.begin(), rim.nodes.end(), mouth) != rim.nodes.end()) rim.polarity = -1;
  }
  // Across the mouth: per node, the nearest node on the loop's far half
  // at the default parameters (the lips together).
  const std::vector<double> neutral = Positions(model_.DefaultParams());
  auto at = [&](int n) { return Eigen::Vector3d(neutral[3 * n], neutral[3 * n + 1], neutral[3 * n + 2]); };
  for (Rim& rim : rims_) {
    if (rim.polarity != -1) continue;
    const int k = static_cast<int>(rim.nodes.size());
    for (int i = 0; i < k; ++i) {
      int nearest = (i + k / 2) % k;
      double d_min = HUGE_VAL;
      for (int step = k / 4; step <= k - k / 4; ++step) {
        const int j = (i + step) % k;
        const double d = (at(rim.nodes[j]) - at(rim.nodes[i])).norm();
        if (d < d_min) d_min = d, nearest = j;
      }
      rim.across.push_back(nearest);
    }
  }
}

std::vector<FaceTracker::EdgeTarget> FaceTracker::FindEdges(const cv::Mat& smooth,
                                                            const std::vector<double>& q,
                                                            double radius, int* considered,
                                                            bool skin_border) const {
  std::vector<EdgeTarget> edges;
  if (considered) *considered = 0;
  const std::vector<double> positions = Positions(q);
  for (const Rim& rim : rims_) {
    const int m = static_cast<int>(rim.nodes.size());
    std::vector<Eigen::Vector2d> pixel(m);
    std::vector<char> ok(m);
    for (int i = 0; i < m; ++i) {
      const int n = rim.nodes[i];
      ok[i] = camera_.Project(Eigen::Vector3d(positions[3 * n], positions[3 * n + 1], positions[3 * n + 2]),
                              &pixel[i]);
    }
    Eigen::Vector2d centre(0, 0);
    int count = 0;
    for (int i = 0; i < m; ++i) {
      if (ok[i]) centre += pixel[i], ++count;
    }
    if (count < 3) continue;
    centre /= count;
    for (int i = 0; i < m; ++i) {
      const int n = rim.nodes[i];
      // The outline above the eyes runs along the hairline, which real faces
      // do not share with the mask: only the cheeks, jaw and chin count.
      if (rim.outline && neutral_y_[n] > 0.0) continue;
      const int a = (i + m - 1) % m, b = (i + 1) % m;
      if (!ok[i] || !ok[a] || !ok[b]) continue;
      const Eigen::Vector2d tangent = pixel[b] - pixel[a];
      if (tangent.norm() < 1e-6) continue;
      // An eye's corners, when acquiring: along the corner's normal (the
      // eye's axis) the opening narrows to nothing, so under the blur its
      // change grows inwards from the tip and the edge found sits a pixel or
      // two inside the corner (or, where that change stays weak, on the skin's
      // texture outside). Both eyes came out narrower, and since the model
      // widens an eye only by moving it (eye_spacing), closer together. The
      // lids beside a corner, whose normals cross the axis, place it.
      if (skin_border && rim.polarity == 0) {
        const Eigen::Vector2d in = pixel[i] - pixel[a], out = pixel[b] - pixel[i];
        if (in.norm() > 1e-9 && out.norm() > 1e-9 &&
            in.normalized().dot(out.normalized()) < std::cos(kEyeCornerTurnDeg * M_PI / 180.0)) {
          continue;
        }
      }
      const bool mouth = rim.polarity == -1;  // see kMouthEdgeFraction
      // Where the mouth is (nearly) closed, no edge (see kClosedMouth).
      if (mouth && ok[rim.across[i]] && (pixel[rim.across[i]] - pixel[i]).norm() < kClosedMouth) continue;
      if (considered) ++*considered;
      Eigen::Vector2d normal = Eigen::Vector2d(-tangent.y(), tangent.x()).normalized();
      if (normal.dot(centre - pixel[i]) < 0) normal = -normal;  // into the loop
      const int steps = static_cast<int>(std::ceil(radius));
      const bool use_chroma = skin_border && chroma_valid_ && rim.outline;
      double best = options_.edge_min_gradient, best_s = NAN;
      double g_best_prev = NAN, g_best_next = NAN;
      std::vector<double> g(2 * steps + 1, NAN);
      for (int k = -steps; k <= steps; ++k) {
        const Eigen::Vector2d f = pixel[i] + (k + 0.5) * normal, h = pixel[i] + (k - 0.5) * normal;
        const double change = Sample(smooth, f.x(), f.y()) - Sample(smooth, h.x(), h.y());
        g[k + steps] = rim.polarity == 0 ? std::fabs(change) : rim.polarity * change;
        if (use_chroma) {
          const cv::Vec2d c = SampleChroma(chroma_, f.x(), f.y()) - SampleChroma(chroma_, h.x(), h.y());
          const double colour_change = std::hypot(c[0], c[1]);
          if (!(g[k + steps] >= colour_change)) g[k + steps] = colour_change;
        }
      }
      // The eyes, when acquiring: the outermost edge of at least half the
      // strongest's change (the skin's border; inside it the iris and pupil
      // make stronger ones).
      double floor = 0;
      if (rim.polarity == 0 && skin_border) {
        for (double v : g) floor = std::max(floor, kEyeEdgeFraction * v);
      }
      if (mouth) {
        for (double v : g) floor = std::max(floor, kMouthEdgeFraction * v);
      }
      for (int k = -steps; k <= steps; ++k) {
        const double v = g[k + steps];
        // The mouth's: the innermost edge above the floor, not the strongest.
        if (!(v > (mouth ? options_.edge_min_gradient : best)) || v < floor) continue;
        if (rim.polarity == 0 && std::isfinite(best_s)) break;
        // A local maximum only (the edge, not its shoulder).
        if (k > -steps && !(v >= g[k + steps - 1])) continue;
        if (k < steps && !(v >= g[k + steps + 1])) continue;
        best = v;
        best_s = k;
        g_best_prev = k > -steps ? g[k + steps - 1] : NAN;
        g_best_next = k < steps ? g[k + steps + 1] : NAN;
      }
      if (!std::isfinite(best_s)) continue;
      if (std::isfinite(g_best_prev) && std::isfinite(g_best_next)) {
        const double d = g_best_prev - 2 * best + g_best_next;
        if (d < 0) best_s += std::clamp(0.5 * (g_best_prev - g_best_next) / d, -0.5, 0.5);
      }
      edges.push_back({n, normal, pixel[i] + best_s * normal, best_s});
    }
  }
  return edges;
}

void FaceTracker::DrawOverlay(const FrameRecord& record, cv::Mat* image) const {
  if (record.tracking) {
    const std::vector<double> positions = Positions(q_);
    const Mesh mesh = MeshFromPositions(model_, positions.data());
    std::vector<Eigen::Vector2d> pixel(mesh.vertices.size());
    std::vector<char> ok(mesh.vertices.size(), 0);
    for (size_t n = 0; n < mesh.vertices.size(); ++n) ok[n] = camera_.Project(mesh.vertices[n], &pixel[n]);
    const Eigen::Vector3d eye = camera_.Center();
    // The mesh at a third of its strength, so the face shows through.
    cv::Mat wire = image->clone();
    constexpr int kShift = 2;  // sub-pixel line positions
    auto fixed = [&](const Eigen::Vector2d& p) {
      return cv::Point(static_cast<int>(std::lround(p.x() * (1 << kShift))),
                       static_cast<int>(std::lround(p.y() * (1 << kShift))));
    };
    for (const Triangle& t : mesh.triangles) {
      if (!ok[t[0]] || !ok[t[1]] || !ok[t[2]]) continue;
      const Eigen::Vector3d& a = mesh.vertices[t[0]];
      const Eigen::Vector3d normal = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
      if (normal.dot(eye - a) <= 0) continue;
      cv::Point pts[3] = {fixed(pixel[t[0]]), fixed(pixel[t[1]]), fixed(pixel[t[2]])};
      const cv::Point* poly = pts;
      const int count = 3;
      cv::polylines(wire, &poly, &count, 1, true, cv::Scalar(90, 230, 90), 1, cv::LINE_AA, kShift);
    }
    cv::addWeighted(wire, 0.45, *image, 0.55, 0.0, *image);
    for (const Rim& rim : rims_) {
      std::vector<cv::Point> loop;
      for (int n : rim.nodes) {
        if (ok[n]) loop.push_back(fixed(pixel[n]));
      }
      const cv::Point* poly = loop.data();
      const int count = static_cast<int>(loop.size());
      cv::polylines(*image, &poly, &count, 1, true, cv::Scalar(60, 255, 60), 1, cv::LINE_AA, kShift);
    }
    for (const Feature& f : features_) {
      cv::circle(*image, fixed(Eigen::Vector2d(f.pixel.x, f.pixel.y)), 2 << kShift, cv::Scalar(255, 200, 0),
                 cv::FILLED, cv::LINE_AA, kShift);
    }
    for (const auto& [name, p] : record.landmarks) {
      cv::circle(*image, fixed(p), 4 << kShift, cv::Scalar(40, 40, 255), cv::FILLED, cv::LINE_AA, kShift);
    }
  }
  const std::string label = "frame " + std::to_string(record.frame) + "  " +
                            (record.tracking ? "tracking" : "LOST");
  cv::rectangle(*image, cv::Rect(0, 0, 230, 26), cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(*image, label, cv::Point(6, 19), cv::FONT_HERSHEY_SIMPLEX, 0.6,
              record.tracking ? cv::Scalar(80, 255, 80) : cv::Scalar(60, 60, 255), 1, cv::LINE_AA);
}

}  // namespace dag::face
