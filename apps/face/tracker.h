// The face tracker of the paper's computer-vision application, on the compiled
// face model and Ceres:
//   * acquisition: OpenCV's Haar cascades find the face (and, where they can,
//     the eyes); a Ceres fit puts the model's landmarks where the detector's box
//     says they are, solving pose, depth (the scale) and the static shape; the
//     static parameters are then held fixed for this person (Model::Prepare);
//   * every frame: features attached to the visible surface (PickSurfacePoints)
//     are followed by pyramidal Lucas-Kanade flow with a forward-backward check;
//     a Ceres solve of the global and local parameters fits the model's surface
//     points to them through the camera (analytic Jacobians, a Cauchy loss, the
//     model's priors and bounds, a prior towards the last frame's expression);
//   * drift: features that stop agreeing with the model are dropped and new ones
//     attached; the detector checks the track every few frames and re-fits when
//     the two disagree;
//   * lost: at a shot cut (the picture changes at once), when the flow loses
//     most features (occlusion), when the solve no longer explains them, or when
//     the face leaves the picture. Lost frames run the detector until a face is
//     back.
#ifndef DAG_APPS_FACE_TRACKER_H_
#define DAG_APPS_FACE_TRACKER_H_

#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/objdetect.hpp>
#include <string>
#include <vector>

#include "dag/camera.h"
#include "dag/ceres_model.h"
#include "dag/mesh.h"
#include "dag/model.h"
#include "scene.h"

namespace dag::face {

// Where Debian's opencv-data puts the cascades.
std::string DefaultCascadeDir();

struct TrackerOptions {
  double fov_deg = kDefaultFovDeg;
  std::string cascade_dir = DefaultCascadeDir();
  int max_features = 90;        // features followed at once
  int min_features = 60;        // new ones are attached below this many
  double cut_threshold = 16.0;  // mean |change| of 64x48 thumbnails, grey levels
  int verify_interval = 10;     // frames between detector checks of the track
  double robust_px = 1.5;       // scale of the Cauchy loss on flow residuals
  double inlier_px = 3.0;       // a feature further from the model is an outlier
  double min_inlier_fraction = 0.5;
  int min_inliers = 12;
  double min_flow_survival = 0.35;  // of the features, per frame (occlusion)
  int max_iterations = 10;          // Ceres, per frame
  // The prior towards the last frame's expressions, per frame. (0.5 is 0.02
  // px better on face-synth's seeds 1-10, but the smiles on Megamind.avi
  // then swing between their bounds from frame to frame and its NME is 0.089
  // for 0.086.)
  double expression_sigma = 0.15;
  // Image edges on the mask's rims (eye and mouth openings, the outline): the
  // acquisition fits them (refining the detector's box), and every frame they
  // hold the track against drift with this weight (0: flow only).
  double edge_weight = 0.3;
  double edge_min_gradient = 6.0;  // grey levels per pixel
  // The acquisition's fit starts from this many values of what one picture
  // says least about (a new person's face_height, each with the jaw closed
  // and half open; a known person's jaw: the centres of equal parts of its
  // declared range) and keeps the fit whose rims sit closest to the image's
  // edges (0: from the defaults only).
  int acquisition_starts = 3;
  // The expressions in the acquisition's fit, once the edges are in: free
  // with the model's prior of this width relative to their ranges (0: held
  // neutral); a new person's jaw is held at its starts. (0.2, 0.3, 0.4 and
  // 0.5 compared on face-synth's seeds 1-10; 0.2 and 0.3 alike on the mean,
  // 0.3 kept for its worst seed.)
  double acquire_expression_sigma = 0.3;
  // A face found within this many frames of losing the track, at the size
  // the lost one had (and, when a cut lost it, where it was and looking like
  // it: the normalised correlation of the middles of the boxes above
  // same_person_similarity), is the same person: the shape is kept.
  int same_person_frames = 90;
  double same_person_similarity = 0.5;
};

// Accumulated time per stage (seconds, this thread's CPU time) and solver
// figures; decode and draw are the caller's, the tracker fills the rest.
struct StageTimes {
  double decode = 0, detect = 0, flow = 0, model = 0, solve = 0, draw = 0;
  long frames = 0, solves = 0, iterations = 0, detections = 0;
};

// What happened in the last frame, for progress lines and tests.
struct FrameInfo {
  int features = 0;  // followed into this frame
  int inliers = 0;
  int iterations = 0;
  double rms_px = 0;   // of the inliers after the solve
  bool detector_ran = false;
  std::string event;  // "acquired", "cut", "occluded", "bad solve",
                      // "left the picture", "re-fitted", "" (nothing)
};

// This thread's CPU time in seconds.
double ThreadSeconds();

class TimedCache;

class FaceTracker {
 public:
  // The model must be the face model (the six landmarks, the three kinds of
  // parameters) and outlive the tracker. Throws std::runtime_error when the
  // cascades cannot be loaded.
  FaceTracker(const Model& model, TrackerOptions options = TrackerOptions());
  ~FaceTracker();
  FaceTracker(const FaceTracker&) = delete;
  FaceTracker& operator=(const FaceTracker&) = delete;

  // The next frame of the video (CV_8UC3, BGR); all frames the same size.
  FrameRecord Process(const cv::Mat& frame);

  bool tracking() const { return tracking_; }
  const std::vector<double>& params() const { return q_; }
  const FrameInfo& info() const { return info_; }
  const StageTimes& times() const { return times_; }
  StageTimes* mutable_times() { return &times_; }
  const PinholeCamera& camera() const { return camera_; }
  // How often a person's shape was prepared (Model::Prepare): once per
  // acquisition; and how often the solver's cache prepared it (once per
  // person too: the static block is held).
  int preparations() const { return preparations_; }
  int cache_preparations() const;

  // The model's wireframe (front-facing triangles), the landmarks and the
  // followed features over `image` (the frame of `record`), with the status and
  // frame number in the top-left corner.
  void DrawOverlay(const FrameRecord& record, cv::Mat* image) const;

 private:
  struct Feature {
    SurfacePoint point;
    cv::Point2f pixel;
  };
  struct Rim {  // a boundary loop of the mask's triangles
    std::vector<int> nodes;  // in order around the loop
    bool outline = false;
    // The sign of the change of brightness going into the loop: +1 brighter
    // (the face inside the outline), -1 darker (the mouth), 0 either (the
    // eyes: white or iris).
    int polarity = 0;
    // The mouth's only: per node, the node across the opening from it (the
    // nearest on the loop's far half at the default parameters), whose
    // distance in the image says how far open the mouth is there.
    std::vector<int> across;
  };
  struct EdgeTarget {
    int node;
    Eigen::Vector2d normal;  // unit, in the image
    Eigen::Vector2d target;  // where the image's edge is
    double offset;           // from the node to it along the normal, pixels
  };
  struct Box {
    double x = 0, y = 0, w = 0, h = 0;
  };

  // `colour`: the frame (BGR), for the outline's edges (empty: grey only).
  bool Acquire(const cv::Mat& gray, const cv::Mat& colour);
  // The largest face in `roi` of widths in [min_width, max_width] (0: any).
  bool Detect(const cv::Mat& gray, const cv::Rect& roi, Box* face, double min_width = 0, double max_width = 0);
  // The eye centres in `face`'s upper quarters: none, or the image's left one
  // and the right one.
  std::vector<cv::Point2d> FindEyes(const cv::Mat& gray, const Box& face);
  void Smooth(const cv::Mat& gray, const cv::Rect& roi);
  // chroma_ of a BGR image in `roi`; chroma_valid_ says whether it was made.
  void SmoothChroma(const cv::Mat& colour, const cv::Rect& roi);
  // A 24x24 thumbnail of the middle of `box` (empty when it is mostly outside).
  cv::Mat Look(const cv::Mat& gray, const Box& box) const;
  void AddCommonTerms(ModelEvaluationCache* cache, ceres::Problem* problem);
  // `colour` (the frame, BGR; may be empty) for the outline's edges.
  void FitToDetection(const cv::Mat& gray, const Box& face, const std::vector<cv::Point2d>& eyes,
                      bool fit_static, const cv::Mat& colour = cv::Mat());
  bool Track(const cv::Mat& gray);
  void Solve(std::vector<double>* q, int* iterations);
  void AttachFeatures(const cv::Mat& gray);
  void Verify(const cv::Mat& gray);
  // Along the image normal of every rim node, within +-radius pixels, the
  // strongest edge of `smooth` (a blurred grey image); *considered (when
  // given): how many rim nodes were searched. The mouth's edge is the
  // innermost strong step into darker (the opening's border), none where the
  // mouth is nearly closed. With skin_border (the acquisition), an eye rim's
  // edge is the outermost of at least half the strongest change instead
  // (every frame, that would take a frame of glasses for it), and its corners
  // are not searched (along a corner's normal the opening narrows to nothing:
  // the edge found is inside it). With skin_border and chroma_valid_, the
  // outline's edge is the stronger of the change of brightness (of its
  // polarity) and the change of colour (either way): against a background as
  // bright as the shaded skin beside it, a face's border shows in its colour
  // only.
  std::vector<EdgeTarget> FindEdges(const cv::Mat& smooth, const std::vector<double>& q,
                                    double radius, int* considered = nullptr,
                                    bool skin_border = false) const;
  // What the acquisition fits the model to: the detector's box, the targets
  // of the landmarks and eye centres in it, the nodes they and the rims need.
  struct AcquisitionTargets {
    Box face;
    std::vector<SurfacePoint> points;
    std::vector<Eigen::Vector2d> targets;
    std::vector<double> weights;
    std::vector<int> nodes;
  };
  // The acquisition's fit from q: the box, then the rims' edges in narrowing
  // bands (smooth_ around the box); `hold_first` held at q in the box's
  // round, `hold_until_last` in every round but the last, where they are free
  // with a narrow prior around q.
  std::vector<double> FitRounds(const AcquisitionTargets& t, std::vector<double> q, bool fit_static,
                                const std::vector<int>& hold_first, const std::vector<int>& hold_until_last);
  // How far the rims at q are from the image's edges of their polarity: the
  // mean over the rim nodes of the squared distance (pixels) to the edge,
  // those without one within 3 pixels counted at 3.
  double EdgeMisfit(const std::vector<double>& q) const;
  // The mask's nostrils in `smooth` near where q puts them (within +-radius
  // pixels): both (true) or none.
  bool FindNostrils(const cv::Mat& smooth, const std::vector<double>& q,
                    double radius, std::vector<Eigen::Vector2d>* found) const;
  void FindRims();
  // The box the detector would give for the model at q.
  Box ExpectedDetection(const std::vector<double>& q) const;
  std::vector<double> Positions(const std::vector<double>& q) const;

  const Model& model_;
  TrackerOptions options_;
  cv::CascadeClassifier face_cascade_;
  cv::CascadeClassifier eye_cascade_;
  std::vector<int> landmark_nodes_;  // kTrackedLandmarks
  int right_eye_inner_ = -1, left_eye_inner_ = -1;
  std::vector<int> static_params_, local_params_, rot_params_;
  std::vector<Rim> rims_;
  std::vector<double> neutral_y_;  // per node, at the default parameters
  SurfacePoint nostrils_[2];       // the subject's right, left

  PinholeCamera camera_;
  int frame_ = 0;
  bool tracking_ = false;
  int since_verify_ = 0;
  Box lost_box_;        // the detector's box of the last tracked frame
  int lost_frame_ = 0;  // the frame the track was lost in
  cv::Mat lost_look_;   // Look() of the last tracked frame
  bool lost_at_cut_ = false;
  cv::Mat prev_gray_;   // the last frame's grey
  std::vector<double> q_;
  std::unique_ptr<PreparedState> prepared_;  // the person's shape
  std::unique_ptr<TimedCache> person_cache_;  // the solves' cache, per person
  int preparations_ = 0;
  int cache_preparations_ = 0;  // of caches of earlier persons
  std::vector<Feature> features_;
  std::vector<cv::Mat> pyramid_, prev_pyramid_;
  cv::Mat gray_;
  cv::Mat smooth_;  // CV_32F, blurred grey, valid around the face
  // CV_32FC2, blurred (R - G, B - G) around the face, made for one
  // acquisition's fit from its frame (chroma_valid_ while it runs).
  cv::Mat chroma_;
  bool chroma_valid_ = false;
  cv::Mat prev_thumb_;
  FrameInfo info_;
  mutable StageTimes times_;  // Positions() counts model time
};

}  // namespace dag::face

#endif  // DAG_APPS_FACE_TRACKER_H_
