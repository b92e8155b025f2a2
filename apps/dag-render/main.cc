// dag-render: any registered model or IR file drawn by the runtime's software
// renderer, with the camera framing the model.
//   dag-render --model NAME|FILE.json [--set name=value ...] --output OUT.png
//              [--size WxH] [--yaw DEG] [--pitch DEG] [--wireframe] [--nodes]
//              [--lod NAME]
//              [--landmarks]
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "dag/dag.h"

namespace {

struct Options {
  std::string model;
  std::vector<std::string> settings;
  std::string output;
  int width = 640;
  int height = 480;
  double yaw = 0.0;
  double pitch = 0.0;
  bool wireframe = false;
  bool nodes = false;
  bool landmarks = false;
  std::string
      lod;  // draw this level of detail's nodes, computed by EvaluateLod
};

constexpr char kUsage[] =
    "usage: dag-render --model NAME|FILE.json [--set name=value ...] "
    "--output OUT.png\n"
    "                  [--size WxH] [--yaw DEG] [--pitch DEG] [--wireframe] "
    "[--nodes]\n"
    "                  [--landmarks] [--lod NAME]\n";

// A usage mistake: one line on standard error, exit status 2 (spec/cli.md).
int Usage(const std::string& message) {
  std::cerr << "dag-render: " << message
            << " (dag-render --help shows the usage)\n";
  return 2;
}

// WxH in pixels, each 16..8192.
bool ParseSize(const std::string& text, int* width, int* height) {
  const size_t x = text.find('x');
  long long w = 0, h = 0;
  if (x == std::string::npos ||
      !dag::ParseWholeNumber(text.substr(0, x), 16, 8192, &w) ||
      !dag::ParseWholeNumber(text.substr(x + 1), 16, 8192, &h)) {
    return false;
  }
  *width = static_cast<int>(w);
  *height = static_cast<int>(h);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    static const std::vector<std::string> kWithValue = {
        "--model", "--set", "--output", "--size", "--yaw", "--pitch", "--lod"};
    if (!has_value && std::find(kWithValue.begin(), kWithValue.end(), arg) !=
                          kWithValue.end()) {
      return Usage(arg + " needs a value");
    }
    if (arg == "--model" && has_value) {
      o.model = argv[++i];
    } else if (arg == "--set" && has_value) {
      o.settings.emplace_back(argv[++i]);
    } else if (arg == "--output" && has_value) {
      o.output = argv[++i];
    } else if (arg == "--size" && has_value) {
      if (!ParseSize(argv[++i], &o.width, &o.height))
        return Usage("--size wants WxH, e.g. 640x480");
    } else if (arg == "--yaw" && has_value) {
      if (!dag::ParseFiniteNumber(argv[++i], &o.yaw))
        return Usage("--yaw wants degrees");
    } else if (arg == "--pitch" && has_value) {
      if (!dag::ParseFiniteNumber(argv[++i], &o.pitch))
        return Usage("--pitch wants degrees");
    } else if (arg == "--wireframe") {
      o.wireframe = true;
    } else if (arg == "--lod" && has_value) {
      o.lod = argv[++i];
    } else if (arg == "--nodes") {
      o.nodes = true;
    } else if (arg == "--landmarks") {
      o.landmarks = true;
    } else if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    } else {
      return Usage("unexpected argument '" + arg + "'");
    }
  }
  if (o.model.empty()) return Usage("--model is required");
  if (o.output.empty()) return Usage("--output is required");
  // The format is the file's extension: one OpenCV cannot write is a usage
  // error, found before anything is computed.
  if (!cv::haveImageWriter(o.output)) {
    return Usage("--output " + o.output +
                 ": no image format has this extension (.png, .jpg, .bmp, "
                 ".tif, ...)");
  }

  try {
    const std::unique_ptr<dag::Model> model = dag::ModelFromOption(o.model);
    const std::vector<double> q = dag::ParamsFromSettings(*model, o.settings);
    const int lod = o.lod.empty() ? -1 : dag::LodFromOption(*model, o.lod);
    const dag::Evaluation e = model->EvaluateAt(q, /*with_jacobian=*/false);
    if (!dag::AllFinite(e.positions.data(),
                        static_cast<int>(e.positions.size()))) {
      std::cerr << "dag-render: the model is not finite at these parameters "
                   "(a degenerate input such as a zero quaternion?)\n";
      return 1;
    }
    const dag::Mesh mesh = dag::MeshFromPositions(*model, e.positions.data());
    const dag::PinholeCamera camera =
        dag::FramingCamera(mesh.vertices, o.width, o.height, o.yaw, o.pitch);

    dag::Renderer renderer(camera, cv::Vec3b(48, 40, 36));
    dag::RenderOptions shading;
    shading.shading = dag::Shading::kGouraud;
    renderer.DrawMesh(mesh, shading);
    if (o.wireframe) renderer.DrawWireframe(mesh, cv::Vec3b(90, 60, 40));
    const int marker = std::max(2, std::min(o.width, o.height) / 160);
    // A model without triangles is a point cloud: its nodes are all there is.
    if (o.nodes || mesh.triangles.empty()) {
      // Dots small enough for dense meshes to stay readable.
      const double spacing =
          std::sqrt(static_cast<double>(o.width) * o.height /
                    std::max<size_t>(1, mesh.vertices.size()));
      const int dot = std::clamp(static_cast<int>(spacing / 12.0), 1, marker);
      renderer.DrawPoints(mesh.vertices, cv::Vec3b(40, 200, 255), dot,
                          /*depth_test=*/true);
    }
    if (lod >= 0) {
      const std::vector<int>& members = model->lods()[lod].nodes;
      std::vector<double> lod_positions(3 * members.size());
      model->EvaluateLod(lod, q.data(), lod_positions.data(), nullptr);
      std::vector<Eigen::Vector3d> points;
      for (size_t k = 0; k < members.size(); ++k) {
        points.emplace_back(lod_positions[3 * k], lod_positions[3 * k + 1],
                            lod_positions[3 * k + 2]);
      }
      renderer.DrawPoints(points, cv::Vec3b(40, 200, 255), marker,
                          /*depth_test=*/true);
    }
    if (o.landmarks) {
      // Every marker first, then the labels placed around all of them.
      std::vector<cv::Point> anchors;
      std::vector<std::string> names;
      for (const dag::Landmark& l : model->landmarks()) {
        const Eigen::Vector3d& p = mesh.vertices[l.node];
        renderer.DrawPoints({p}, cv::Vec3b(40, 40, 230), 2 * marker,
                            /*depth_test=*/false);
        Eigen::Vector2d pixel;
        if (camera.Project(p, &pixel) && camera.InImage(pixel)) {
          anchors.emplace_back(static_cast<int>(std::lround(pixel.x())),
                               static_cast<int>(std::lround(pixel.y())));
          names.push_back(l.name);
        }
      }
      dag::DrawLabels(&renderer.mutable_image(), anchors, names, 2 * marker);
    }
    if (!cv::imwrite(o.output, renderer.image())) {
      std::cerr << "dag-render: cannot write " << o.output << "\n";
      return 1;
    }
  } catch (const dag::UsageError& e) {
    std::cerr << "dag-render: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dag-render: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
