#include "synth.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "dag/render.h"

namespace dag::face {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The texture covers this window of the neutral mask's (x, y), in mm.
constexpr double kTexX0 = -80.0, kTexX1 = 80.0;
constexpr double kTexY0 = -122.0, kTexY1 = 84.0;
constexpr int kTexSize = 512;

// Smooth value noise: a coarse random grid resized with cubic interpolation.
cv::Mat ValueNoise(std::mt19937* rng, int size, int cells) {
  cv::Mat grid(cells + 3, cells + 3, CV_32F);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int r = 0; r < grid.rows; ++r) {
    for (int c = 0; c < grid.cols; ++c) grid.at<float>(r, c) = u(*rng);
  }
  cv::Mat big;
  cv::resize(grid, big, cv::Size(size * (cells + 3) / cells, size * (cells + 3) / cells),
             0, 0, cv::INTER_CUBIC);
  return big(cv::Rect(size / cells, size / cells, size, size)).clone();
}

struct Point2 {
  double x, y;
};

double Dist(Point2 a, Point2 b) { return std::hypot(a.x - b.x, a.y - b.y); }

// Distance from p to the segment ab.
double SegmentDist(Point2 p, Point2 a, Point2 b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double t =
      std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
  return Dist(p, {a.x + t * dx, a.y + t * dy});
}

double Smooth(double e0, double e1, double v) {
  const double t = std::clamp((v - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// The skin of one person, painted in the mask's (x, y) millimetres: the
// features sit where the neutral mask's landmarks are.
cv::Mat PaintTexture(const Model& model, const std::vector<double>& neutral,
                     unsigned seed, cv::Vec3d skin) {
  auto landmark = [&](const char* name) {
    const int l = model.FindLandmark(name);
    if (l < 0) {
      throw std::invalid_argument(std::string("the model has no landmark ") +
                                  name);
    }
    const int n = model.landmarks()[l].node;
    return Point2{neutral[3 * n], neutral[3 * n + 1]};
  };
  const Point2 eye_out[2] = {landmark("right_eye_outer"), landmark("left_eye_outer")};
  const Point2 eye_in[2] = {landmark("right_eye_inner"), landmark("left_eye_inner")};
  const Point2 brow[2] = {landmark("right_brow"), landmark("left_brow")};
  const Point2 mouth[2] = {landmark("mouth_right"), landmark("mouth_left")};
  const Point2 upper_lip = landmark("upper_lip");
  const Point2 lower_lip = landmark("lower_lip");
  const Point2 nose = landmark("nose_tip");

  std::mt19937 rng(seed);
  const cv::Mat broad = ValueNoise(&rng, kTexSize, 8);
  const cv::Mat blotch = ValueNoise(&rng, kTexSize, 70);
  const cv::Mat fine = ValueNoise(&rng, kTexSize, 160);
  cv::Mat texture(kTexSize, kTexSize, CV_8UC3);
  for (int r = 0; r < kTexSize; ++r) {
    for (int c = 0; c < kTexSize; ++c) {
      const Point2 p{kTexX0 + (kTexX1 - kTexX0) * c / (kTexSize - 1.0),
                     kTexY1 - (kTexY1 - kTexY0) * r / (kTexSize - 1.0)};
      cv::Vec3d color = skin * (1.0 + 0.08 * broad.at<float>(r, c));
      // Freckle-like blotches and pores: corners for the flow everywhere.
      color *= 1.0 + 0.16 * blotch.at<float>(r, c) + 0.07 * fine.at<float>(r, c);
      // Cheeks a little redder.
      for (int s = 0; s < 2; ++s) {
        const double d = Dist(p, {(eye_out[s].x + mouth[s].x) / 2, -35.0});
        color += cv::Vec3d(-8, -10, 12) * std::exp(-d * d / 300.0);
      }
      double dark = 0.0;  // 0: skin, 1: dark hair colour
      for (int s = 0; s < 2; ++s) {
        // Brow: a band through the brow landmark from above the inner eye
        // corner to beyond the outer one, thickest in the middle.
        const Point2 a{eye_in[s].x * 0.9, brow[s].y - 2.0};
        const Point2 b{eye_out[s].x + (eye_out[s].x - eye_in[s].x) * 0.12,
                       brow[s].y - 3.5};
        const Point2 m{brow[s].x, brow[s].y + 1.0};
        const double d = std::min(SegmentDist(p, a, m), SegmentDist(p, m, b));
        const double along = std::clamp(1.0 - Dist(p, m) / Dist(a, b), 0.3, 1.0);
        dark = std::max(dark, 1.0 - Smooth(2.2 * along, 3.4 * along, d));
        // Lids: a dark line along the eye opening's upper edge, shadow around.
        const Point2 c0{(eye_in[s].x + eye_out[s].x) / 2, (eye_in[s].y + eye_out[s].y) / 2};
        const double ex = (p.x - c0.x) / (Dist(eye_in[s], eye_out[s]) / 2 + 3.0);
        const double ey = (p.y - c0.y) / 9.0;
        const double e = ex * ex + ey * ey;
        color *= 1.0 - 0.12 * std::exp(-e * 1.5);
      }
      // Lips: a lens between the corners, to the lip landmarks and a bit beyond.
      {
        const double half = Dist(mouth[0], mouth[1]) / 2 + 1.0;
        const double cx = (mouth[0].x + mouth[1].x) / 2;
        const double cy = (mouth[0].y + mouth[1].y) / 2;
        const double u = (p.x - cx) / half;
        if (std::fabs(u) < 1.0) {
          const double profile = std::sqrt(1.0 - u * u);
          const double top = cy + (upper_lip.y - cy + 3.0) * profile;
          const double bottom = cy + (lower_lip.y - cy - 4.0) * profile;
          const double inside = std::min(Smooth(top + 0.8, top - 0.8, p.y),
                                         Smooth(bottom - 0.8, bottom + 0.8, p.y));
          color = color * (1 - inside) + cv::Vec3d(70, 70, 165) * inside *
                                             (1.0 + 0.1 * fine.at<float>(r, c));
        }
      }
      // Nostrils.
      for (int s = 0; s < 2; ++s) {
        const double dx = (p.x - (s ? 1 : -1) * kNostrilX) / 3.2;
        const double dy = (p.y - (nose.y - kNostrilBelowTip)) / 1.8;
        color *= 1.0 - 0.75 * std::exp(-(dx * dx + dy * dy) * 2.0);
      }
      color = color * (1 - dark) + cv::Vec3d(30, 38, 50) * dark;
      for (int k = 0; k < 3; ++k) {
        texture.at<cv::Vec3b>(r, c)[k] = cv::saturate_cast<uchar>(color[k]);
      }
    }
  }
  return texture;
}

// A room behind the face: soft dark shapes with some texture.
cv::Mat PaintBackground(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  const int size = std::max(width, height);
  const cv::Mat broad = ValueNoise(&rng, size, 5);
  const cv::Mat detail = ValueNoise(&rng, size, 60);
  cv::Mat image(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      const double v = 70 + 35 * broad.at<float>(r, c) + 12 * detail.at<float>(r, c);
      image.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(v * 1.05),
                                            cv::saturate_cast<uchar>(v * 0.95),
                                            cv::saturate_cast<uchar>(v * 0.85));
    }
  }
  return image;
}

// 0 outside [first, last), rising smoothly to 1 in the middle.
double Bump(int frame, std::pair<int, int> range) {
  if (frame < range.first || frame >= range.second) return 0.0;
  const double t = (frame - range.first + 0.5) / (range.second - range.first);
  return std::sin(kPi * t);
}

bool Inside(int frame, std::pair<int, int> range) {
  return frame >= range.first && frame < range.second;
}

}  // namespace

FaceSynth::FaceSynth(const Model& model, SynthOptions options)
    : model_(model),
      options_(std::move(options)),
      camera_(VideoCamera(options_.width, options_.height, options_.fov_deg)),
      noise_rng_(options_.noise_seed) {
  if (options_.frames < 1) throw std::invalid_argument("no frames");
  const std::vector<double> neutral = model_.EvaluateAt(model_.DefaultParams(), false).positions;
  for (int n = 0; n < model_.num_nodes(); ++n) {
    uvs_.emplace_back((neutral[3 * n] - kTexX0) / (kTexX1 - kTexX0),
                      (neutral[3 * n + 1] - kTexY0) / (kTexY1 - kTexY0));
  }
  textures_[0] = PaintTexture(model_, neutral, options_.seed, cv::Vec3d(120, 152, 200));
  textures_[1] = PaintTexture(model_, neutral, options_.seed + 101, cv::Vec3d(95, 130, 175));
  background_ = PaintBackground(options_.width, options_.height, options_.seed + 5);
}

std::vector<double> FaceSynth::Params(int frame) const {
  std::vector<double> q = model_.DefaultParams();
  const int person = Person(frame);
  const double t = frame / options_.fps + (person ? 2.3 : 0.0);
  const double a = options_.motion;
  auto set = [&](const char* name, double v) {
    const int i = model_.FindParam(name);
    if (i >= 0) q[i] = v;
  };
  // Static shape: not the generic mask.
  set("face_width", person ? 0.94 : 1.06);
  set("face_height", person ? 1.05 : 0.96);
  set("jaw_width", person ? 0.95 : 1.05);
  set("eye_spacing", person ? -1.5 : 2.0);
  set("nose_length", person ? 2.0 : -2.0);
  // Expressions.
  set("jaw", std::clamp(0.32 * (1 - std::cos(2 * kPi * t / 2.6)), 0.0, 1.0));
  set("brow", 0.6 * std::sin(2 * kPi * t / 3.1));
  set("smile_left", 0.5 * std::sin(2 * kPi * t / 3.7));
  set("smile_right", 0.45 * std::sin(2 * kPi * t / 4.1 + 0.7));
  // Pose.
  const double deg = kPi / 180.0;
  const double yaw = a * 18 * deg * std::sin(2 * kPi * t / 5.0);
  const double pitch = a * 9 * deg * std::sin(2 * kPi * t / 3.9 + 0.5);
  const double roll = a * 7 * deg * std::sin(2 * kPi * t / 4.6 + 1.1);
  const std::array<double, 4> rot = QuaternionFromAngles(yaw, pitch, roll);
  set("rot[0]", rot[0]);
  set("rot[1]", rot[1]);
  set("rot[2]", rot[2]);
  set("rot[3]", rot[3]);
  double x = a * 30 * std::sin(2 * kPi * t / 6.3) + (person ? -60 : 0);
  const double y = a * 18 * std::sin(2 * kPi * t / 4.4 + 0.3) + 12;
  const double z = -options_.distance + a * 70 * std::sin(2 * kPi * t / 7.1);
  for (const auto& exit : options_.exits) {
    // Out to the right: far enough for the whole face to leave the picture.
    const double half_view = options_.distance * options_.width / 2 / camera_.fx();
    x += Bump(frame, exit) * (half_view + 150.0 - x) * 1.25;
  }
  set("t[0]", x);
  set("t[1]", y);
  set("t[2]", z);
  return q;
}

cv::Mat FaceSynth::Render(int frame, FrameRecord* truth) {
  const std::vector<double> q = Params(frame);
  const std::vector<double> positions = model_.EvaluateAt(q, false).positions;
  Mesh mesh = MeshFromPositions(model_, positions.data());
  mesh.uvs = uvs_;

  cv::Mat background = background_.clone();
  if (Person(frame)) cv::flip(background_, background, 1);
  // Behind the openings of the mask: eyeballs (white, an iris looking about)
  // and the inside of the mouth, drawn on the background so that the mask's
  // holes show them.
  {
    auto node_pixel = [&](const char* name, Eigen::Vector3d offset) {
      const int n = model_.landmarks()[model_.FindLandmark(name)].node;
      Eigen::Vector2d p(0, 0);
      const Eigen::Vector3d x(positions[3 * n], positions[3 * n + 1], positions[3 * n + 2]);
      camera_.Project(x + offset, &p);
      return cv::Point2d(p.x(), p.y());
    };
    const double mm = camera_.fx() / options_.distance;  // pixels per mm, roughly
    const double t = frame / options_.fps;
    const cv::Point2d gaze(2.0 * mm * std::sin(2 * kPi * t / 2.9), 1.0 * mm * std::sin(2 * kPi * t / 3.7));
    const char* corners[2][2] = {{"right_eye_outer", "right_eye_inner"}, {"left_eye_outer", "left_eye_inner"}};
    for (const auto& eye : corners) {
      const cv::Point2d a = node_pixel(eye[0], Eigen::Vector3d::Zero());
      const cv::Point2d b = node_pixel(eye[1], Eigen::Vector3d::Zero());
      const cv::Point2d c = 0.5 * (a + b);
      const double half = 0.5 * cv::norm(a - b);
      const double angle = std::atan2(b.y - a.y, b.x - a.x) * 180 / kPi;
      cv::ellipse(background, cv::RotatedRect(c, cv::Size2f(2.6 * half, 1.4 * half), angle),
                  cv::Scalar(225, 232, 238), cv::FILLED, cv::LINE_AA);
      cv::circle(background, c + gaze, static_cast<int>(0.42 * half), cv::Scalar(60, 85, 70), cv::FILLED,
                 cv::LINE_AA);
      cv::circle(background, c + gaze, static_cast<int>(0.2 * half), cv::Scalar(15, 15, 15), cv::FILLED,
                 cv::LINE_AA);
    }
    const cv::Point2d ml = node_pixel("mouth_left", Eigen::Vector3d::Zero());
    const cv::Point2d mr = node_pixel("mouth_right", Eigen::Vector3d::Zero());
    const cv::Point2d up = node_pixel("upper_lip", Eigen::Vector3d::Zero());
    const cv::Point2d lo = node_pixel("lower_lip", Eigen::Vector3d::Zero());
    const double angle = std::atan2(ml.y - mr.y, ml.x - mr.x) * 180 / kPi;
    cv::ellipse(background,
                cv::RotatedRect(0.5 * (up + lo), cv::Size2f(1.1 * cv::norm(ml - mr), 1.4 * cv::norm(up - lo) + 6),
                                angle),
                cv::Scalar(35, 30, 70), cv::FILLED, cv::LINE_AA);
  }
  Renderer renderer(camera_, background);
  RenderOptions look;
  look.shading = Shading::kGouraud;
  look.texture = &textures_[Person(frame)];
  look.cull_back_faces = true;
  const double t = frame / options_.fps;
  look.light = Eigen::Vector3d(0.5 * std::sin(2 * kPi * t / 5.5), -0.4,
                               -1.0).normalized();
  look.ambient = 0.45 + 0.1 * std::sin(2 * kPi * t / 3.3);
  renderer.DrawMesh(mesh, look);
  cv::Mat image = renderer.image().clone();

  FrameRecord record;
  record.frame = frame;
  DescribeFace(model_, camera_, q, positions.data(), &record);
  bool covered = false;
  for (const auto& range : options_.occlusions) {
    if (!Inside(frame, range) || !record.face_box) continue;
    // A hand-like board slides over the face, covering all of it mid-range.
    const auto& b = *record.face_box;
    const double cover = std::min(1.0, 2.0 * Bump(frame, range));
    const int w = static_cast<int>(b[2] * 1.3);
    const int x1 = static_cast<int>(b[0] - 0.15 * b[2] + cover * w);
    cv::rectangle(image, cv::Point(x1 - w, static_cast<int>(b[1] - 0.2 * b[3])),
                  cv::Point(x1, static_cast<int>(b[1] + 1.2 * b[3])),
                  cv::Scalar(90, 120, 160), cv::FILLED);
    covered = covered || cover > 0.3;
  }
  int inside = 0;
  for (const auto& [name, p] : record.landmarks) inside += camera_.InImage(p);
  record.tracking = !covered && inside == static_cast<int>(kTrackedLandmarks.size());

  if (options_.noise_sigma > 0) {
    cv::Mat noise(image.size(), CV_16SC3);
    noise_rng_.fill(noise, cv::RNG::NORMAL, 0, options_.noise_sigma);
    cv::Mat wide;
    image.convertTo(wide, CV_16SC3);
    wide += noise;
    wide.convertTo(image, CV_8UC3);
  }
  if (truth) *truth = std::move(record);
  return image;
}

}  // namespace dag::face
