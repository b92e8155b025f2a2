#include "dag/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <set>
#include <stdexcept>
#include <utility>

namespace dag {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

cv::Vec3b Scale(cv::Vec3b color, double intensity) {
  return cv::Vec3b(cv::saturate_cast<uchar>(color[0] * intensity),
                   cv::saturate_cast<uchar>(color[1] * intensity),
                   cv::saturate_cast<uchar>(color[2] * intensity));
}

double Lambert(const Eigen::Vector3d& normal, const Eigen::Vector3d& light,
               double ambient) {
  return ambient + (1.0 - ambient) * std::max(0.0, normal.dot(light));
}

cv::Vec3b SampleBilinear(const cv::Mat& texture, const Eigen::Vector2d& uv) {
  const double x = std::clamp(uv.x(), 0.0, 1.0) * (texture.cols - 1);
  const double y = (1.0 - std::clamp(uv.y(), 0.0, 1.0)) * (texture.rows - 1);
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, texture.cols - 1);
  const int y1 = std::min(y0 + 1, texture.rows - 1);
  const double fx = x - x0;
  const double fy = y - y0;
  cv::Vec3b out;
  for (int c = 0; c < 3; ++c) {
    const double top = (1 - fx) * texture.at<cv::Vec3b>(y0, x0)[c] +
                       fx * texture.at<cv::Vec3b>(y0, x1)[c];
    const double bottom = (1 - fx) * texture.at<cv::Vec3b>(y1, x0)[c] +
                          fx * texture.at<cv::Vec3b>(y1, x1)[c];
    out[c] = cv::saturate_cast<uchar>((1 - fy) * top + fy * bottom);
  }
  return out;
}

}  // namespace

Renderer::Renderer(const PinholeCamera& camera, cv::Vec3b background)
    : camera_(camera),
      image_(camera.height(), camera.width(), CV_8UC3,
             cv::Scalar(background[0], background[1], background[2])),
      depth_(camera.height(), camera.width(), CV_64FC1, cv::Scalar(kInfinity)),
      triangles_(camera.height(), camera.width(), CV_32SC1, cv::Scalar(-1)) {}

Renderer::Renderer(const PinholeCamera& camera, const cv::Mat& background)
    : camera_(camera),
      depth_(camera.height(), camera.width(), CV_64FC1, cv::Scalar(kInfinity)),
      triangles_(camera.height(), camera.width(), CV_32SC1, cv::Scalar(-1)) {
  if (background.cols != camera.width() || background.rows != camera.height()) {
    throw std::invalid_argument(
        "Renderer: the background is not the camera's image size");
  }
  if (background.type() == CV_8UC3) {
    image_ = background.clone();
  } else if (background.type() == CV_8UC1) {
    cv::cvtColor(background, image_, cv::COLOR_GRAY2BGR);
  } else {
    throw std::invalid_argument(
        "Renderer: the background must be CV_8UC3 or CV_8UC1");
  }
}

void Renderer::Clear(cv::Vec3b background) {
  image_.setTo(cv::Scalar(background[0], background[1], background[2]));
  ClearDepth();
}

void Renderer::ClearDepth() {
  depth_.setTo(cv::Scalar(kInfinity));
  triangles_.setTo(cv::Scalar(-1));
}

// Projects each triangle, culls and rasterises it with a depth test at pixel
// centres; fragment(triangle, x, y, barycentric) runs for every pixel that
// passes (after the depth is written). Barycentric coordinates are
// perspective-correct.
template <typename Fragment>
int Renderer::Rasterize(const Mesh& mesh, bool cull_back_faces,
                        Fragment&& fragment) {
  const int width = camera_.width();
  const int height = camera_.height();
  std::vector<Eigen::Vector3d> camera_points(mesh.vertices.size());
  std::vector<Eigen::Vector2d> pixels(mesh.vertices.size());
  std::vector<char> projectable(mesh.vertices.size());
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    camera_points[v] = camera_.ToCamera(mesh.vertices[v]);
    projectable[v] = camera_.ProjectCameraPoint(camera_points[v], &pixels[v]);
  }
  int drawn = 0;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Triangle& tri = mesh.triangles[t];
    if (!projectable[tri[0]] || !projectable[tri[1]] || !projectable[tri[2]])
      continue;
    const Eigen::Vector3d& p0 = camera_points[tri[0]];
    const Eigen::Vector3d normal =
        (camera_points[tri[1]] - p0).cross(camera_points[tri[2]] - p0);
    if (cull_back_faces && !(normal.dot(p0) < 0.0)) continue;
    const Eigen::Vector2d s[3] = {pixels[tri[0]], pixels[tri[1]],
                                  pixels[tri[2]]};
    const double inverse_z[3] = {1.0 / camera_points[tri[0]].z(),
                                 1.0 / camera_points[tri[1]].z(),
                                 1.0 / camera_points[tri[2]].z()};
    const double area = (s[1] - s[0]).x() * (s[2] - s[0]).y() -
                        (s[1] - s[0]).y() * (s[2] - s[0]).x();
    if (!(std::fabs(area) > 1e-12)) continue;
    const double min_x = std::min({s[0].x(), s[1].x(), s[2].x()});
    const double max_x = std::max({s[0].x(), s[1].x(), s[2].x()});
    const double min_y = std::min({s[0].y(), s[1].y(), s[2].y()});
    const double max_y = std::max({s[0].y(), s[1].y(), s[2].y()});
    const int x0 = std::max(0, static_cast<int>(std::ceil(min_x)));
    const int x1 = std::min(width - 1, static_cast<int>(std::floor(max_x)));
    const int y0 = std::max(0, static_cast<int>(std::ceil(min_y)));
    const int y1 = std::min(height - 1, static_cast<int>(std::floor(max_y)));
    if (x0 > x1 || y0 > y1) continue;
    ++drawn;
    const double inverse_area = 1.0 / area;
    for (int y = y0; y <= y1; ++y) {
      double* depth_row = depth_.ptr<double>(y);
      for (int x = x0; x <= x1; ++x) {
        // Screen-space barycentric coordinates from the edge functions.
        double l[3];
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector2d& a = s[(k + 1) % 3];
          const Eigen::Vector2d& b = s[(k + 2) % 3];
          l[k] =
              ((b.x() - a.x()) * (y - a.y()) - (b.y() - a.y()) * (x - a.x())) *
              inverse_area;
        }
        if (l[0] < -1e-9 || l[1] < -1e-9 || l[2] < -1e-9) continue;
        // 1/z is linear in screen space.
        const double w[3] = {l[0] * inverse_z[0], l[1] * inverse_z[1],
                             l[2] * inverse_z[2]};
        const double sum = w[0] + w[1] + w[2];
        const double z = 1.0 / sum;
        if (!(z < depth_row[x])) continue;
        depth_row[x] = z;
        triangles_.at<int>(y, x) = static_cast<int>(t);
        const double b[3] = {w[0] * z, w[1] * z, w[2] * z};
        fragment(t, x, y, b);
      }
    }
  }
  return drawn;
}

int Renderer::DrawMesh(const Mesh& mesh, const RenderOptions& options) {
  const Eigen::Matrix3d& R = camera_.rotation();
  const Eigen::Vector3d light =
      options.light.norm() > 0.0 ? Eigen::Vector3d(options.light.normalized())
                                 : Eigen::Vector3d(0.0, 0.0, -1.0);
  const bool textured = options.texture != nullptr &&
                        !options.texture->empty() &&
                        options.texture->type() == CV_8UC3 && mesh.has_uvs();
  if (options.texture != nullptr && !options.texture->empty() &&
      options.texture->type() != CV_8UC3) {
    throw std::invalid_argument(
        "Renderer::DrawMesh: the texture must be CV_8UC3");
  }

  // Intensity per vertex (Gouraud) or per triangle (flat), lighting the side
  // that faces the camera.
  std::vector<double> vertex_intensity;
  std::vector<double> triangle_intensity;
  if (options.shading == Shading::kGouraud) {
    const std::vector<Eigen::Vector3d> normals = VertexNormals(mesh);
    vertex_intensity.resize(mesh.vertices.size());
    for (size_t v = 0; v < mesh.vertices.size(); ++v) {
      Eigen::Vector3d n = R * normals[v];
      if (n.dot(camera_.ToCamera(mesh.vertices[v])) > 0.0) n = -n;
      vertex_intensity[v] = Lambert(n, light, options.ambient);
    }
  } else {
    triangle_intensity.resize(mesh.triangles.size());
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Triangle& tri = mesh.triangles[t];
      const Eigen::Vector3d p0 = camera_.ToCamera(mesh.vertices[tri[0]]);
      Eigen::Vector3d n =
          (camera_.ToCamera(mesh.vertices[tri[1]]) - p0)
              .cross(camera_.ToCamera(mesh.vertices[tri[2]]) - p0);
      n = n.norm() > 0.0 ? Eigen::Vector3d(n.normalized())
                         : Eigen::Vector3d::Zero();
      if (n.dot(p0) > 0.0) n = -n;
      triangle_intensity[t] = Lambert(n, light, options.ambient);
    }
  }

  return Rasterize(mesh, options.cull_back_faces,
                   [&](size_t t, int x, int y, const double* b) {
                     const Triangle& tri = mesh.triangles[t];
                     const double intensity =
                         options.shading == Shading::kGouraud
                             ? b[0] * vertex_intensity[tri[0]] +
                                   b[1] * vertex_intensity[tri[1]] +
                                   b[2] * vertex_intensity[tri[2]]
                             : triangle_intensity[t];
                     cv::Vec3b base = options.color;
                     if (textured) {
                       const Eigen::Vector2d uv = b[0] * mesh.uvs[tri[0]] +
                                                  b[1] * mesh.uvs[tri[1]] +
                                                  b[2] * mesh.uvs[tri[2]];
                       base = SampleBilinear(*options.texture, uv);
                     }
                     image_.at<cv::Vec3b>(y, x) = Scale(base, intensity);
                   });
}

int Renderer::DrawDepth(const Mesh& mesh, bool cull_back_faces) {
  return Rasterize(mesh, cull_back_faces,
                   [](size_t, int, int, const double*) {});
}

int Renderer::TriangleAt(const Eigen::Vector2d& pixel) const {
  if (!camera_.InImage(pixel)) return -1;
  const int x = static_cast<int>(std::lround(pixel.x()));
  const int y = static_cast<int>(std::lround(pixel.y()));
  if (x < 0 || y < 0 || x >= triangles_.cols || y >= triangles_.rows) return -1;
  return triangles_.at<int>(y, x);
}

double Renderer::DepthAt(const Eigen::Vector2d& pixel) const {
  if (!camera_.InImage(pixel)) return kInfinity;
  const int x = static_cast<int>(std::lround(pixel.x()));
  const int y = static_cast<int>(std::lround(pixel.y()));
  if (x < 0 || y < 0 || x >= depth_.cols || y >= depth_.rows) return kInfinity;
  return depth_.at<double>(y, x);
}

bool Renderer::PassesDepthTest(const Eigen::Vector2d& pixel, double z,
                               double depth_tolerance) const {
  return z <= DepthAt(pixel) + depth_tolerance * std::fabs(z);
}

void Renderer::DrawWireframe(const Mesh& mesh, cv::Vec3b color, bool depth_test,
                             double depth_tolerance) {
  std::set<std::pair<int, int>> edges;
  for (const Triangle& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      edges.emplace(std::min(t[k], t[(k + 1) % 3]),
                    std::max(t[k], t[(k + 1) % 3]));
    }
  }
  for (const auto& [a, b] : edges) {
    const Eigen::Vector3d pa = camera_.ToCamera(mesh.vertices[a]);
    const Eigen::Vector3d pb = camera_.ToCamera(mesh.vertices[b]);
    Eigen::Vector2d sa, sb;
    if (!camera_.ProjectCameraPoint(pa, &sa) ||
        !camera_.ProjectCameraPoint(pb, &sb))
      continue;
    const double length = (sb - sa).lpNorm<Eigen::Infinity>();
    if (length > 4.0 * (camera_.width() + camera_.height()))
      continue;  // nearly at the eye
    const int steps = std::max(1, static_cast<int>(std::ceil(length)));
    for (int i = 0; i <= steps; ++i) {
      const double f = static_cast<double>(i) / steps;
      const Eigen::Vector2d s = sa + f * (sb - sa);
      if (!camera_.InImage(s)) continue;
      const double z = 1.0 / ((1.0 - f) / pa.z() + f / pb.z());
      if (depth_test && !PassesDepthTest(s, z, depth_tolerance)) continue;
      image_.at<cv::Vec3b>(static_cast<int>(std::lround(s.y())),
                           static_cast<int>(std::lround(s.x()))) = color;
    }
  }
}

void Renderer::DrawPoints(const std::vector<Eigen::Vector3d>& points,
                          cv::Vec3b color, int radius, bool depth_test,
                          double depth_tolerance) {
  for (const Eigen::Vector3d& world : points) {
    const Eigen::Vector3d p = camera_.ToCamera(world);
    Eigen::Vector2d s;
    if (!camera_.ProjectCameraPoint(p, &s) || !camera_.InImage(s)) continue;
    if (depth_test && !PassesDepthTest(s, p.z(), depth_tolerance)) continue;
    const cv::Point center(static_cast<int>(std::lround(s.x())),
                           static_cast<int>(std::lround(s.y())));
    if (radius <= 0) {
      image_.at<cv::Vec3b>(center) = color;
    } else {
      cv::circle(image_, center, radius,
                 cv::Scalar(color[0], color[1], color[2]), cv::FILLED,
                 cv::LINE_AA);
    }
  }
}

namespace {

// Overlap of a box with a disc (the area of their bounding boxes' overlap).
int DiscOverlap(const cv::Rect& box, cv::Point centre, int radius) {
  const cv::Rect disc(centre.x - radius, centre.y - radius, 2 * radius + 1,
                      2 * radius + 1);
  return (box & disc).area();
}

// How far a box lies from a point along x and along y (0 where it spans it).
cv::Point GapToBox(const cv::Rect& box, cv::Point p) {
  return {std::max({box.x - p.x, p.x - (box.x + box.width), 0}),
          std::max({box.y - p.y, p.y - (box.y + box.height), 0})};
}

}  // namespace

std::vector<cv::Rect> PlaceLabels(const std::vector<cv::Point>& anchors,
                                  const std::vector<cv::Size>& sizes,
                                  cv::Size image, int marker_radius) {
  if (anchors.size() != sizes.size()) {
    throw std::invalid_argument("PlaceLabels: one size per anchor");
  }
  const size_t n = anchors.size();
  std::vector<cv::Rect> boxes(n);
  if (n == 0) return boxes;
  double cx = 0.0;
  for (const cv::Point& a : anchors) cx += a.x;
  cx /= static_cast<double>(n);
  // Top to bottom, then left to right: neighbours are placed one after another.
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return anchors[a].y != anchors[b].y ? anchors[a].y < anchors[b].y
                                        : anchors[a].x < anchors[b].x;
  });
  const cv::Rect frame(0, 0, image.width, image.height);
  std::vector<cv::Rect> placed;
  for (size_t i : order) {
    const cv::Point a = anchors[i];
    const cv::Size s = sizes[i];
    const bool right_first = a.x >= cx;
    const int step = std::max(2, s.height / 3);
    const int reach = std::max(image.width, image.height) / 2;
    cv::Rect best;
    double best_cost = -1.0;
    // Every box on a grid around the anchor. The cost: overlaps first (with the
    // frame's edge, the boxes placed so far, every marker), then the gap between
    // the box and its anchor, and a little for the side towards the anchors'
    // centre.
    for (int dy = -reach; dy <= reach; dy += step) {
      for (int dx = -reach - s.width; dx <= reach; dx += step) {
        const cv::Rect box(a.x + dx, a.y - s.height / 2 + dy, s.width, s.height);
        double cost = 0.0;
        if ((box & frame) != box) cost += 1e12;
        for (const cv::Rect& p : placed) cost += 1e6 * (box & p).area();
        for (const cv::Point& m : anchors) {
          cost += 1e6 * DiscOverlap(box, m, marker_radius);
        }
        const cv::Point gap = GapToBox(box, a);
        cost += std::hypot(gap.x, 2 * gap.y);  // beside the anchor rather than over it
        const bool right = box.x + box.width / 2 >= a.x;
        if (right != right_first) cost += 8.0;
        if (best_cost < 0.0 || cost < best_cost) {
          best_cost = cost;
          best = box;
        }
      }
    }
    boxes[i] = best;
    placed.push_back(best);
  }
  return boxes;
}

void DrawLabels(cv::Mat* image, const std::vector<cv::Point>& anchors,
                const std::vector<std::string>& texts, int marker_radius,
                double scale) {
  std::vector<cv::Size> sizes;
  std::vector<int> baselines;
  for (const std::string& t : texts) {
    int baseline = 0;
    sizes.push_back(cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline));
    sizes.back().height += baseline;
    baselines.push_back(baseline);
  }
  const std::vector<cv::Rect> boxes =
      PlaceLabels(anchors, sizes, image->size(), marker_radius);
  for (size_t i = 0; i < texts.size(); ++i) {
    const cv::Rect& b = boxes[i];
    const cv::Point a = anchors[i];
    // A leader line when the box is not right beside its anchor.
    const cv::Point gap = GapToBox(b, a);
    if (gap.x > marker_radius + 4 || gap.y > 0) {
      const cv::Point end(std::clamp(a.x, b.x, b.x + b.width),
                          std::clamp(a.y, b.y, b.y + b.height));
      cv::line(*image, a, end, cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
    }
    cv::putText(*image, texts[i], cv::Point(b.x, b.y + b.height - baselines[i]),
                cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(230, 230, 230), 1,
                cv::LINE_AA);
  }
}

}  // namespace dag
