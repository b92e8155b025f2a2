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
#include <limits>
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

constexpr double kAny = std::numeric_limits<double>::max();

}  // namespace

int main(int argc, char** argv) {
  Options o;
  dag::CommandLine cli(
      "dag-render",
      "dag-render --model NAME|FILE.json [--set NAME=VALUE ...] -o OUT.png\n"
      "                  [--size WxH] [--yaw DEG] [--pitch DEG] [--wireframe] "
      "[--nodes]\n"
      "                  [--landmarks] [--lod NAME]",
      "A model at its parameters drawn by the runtime's software renderer, "
      "the camera\nfitted to the model (spec/cli.md).");
  cli.Text("--model", &o.model)
      .Help(
          "NAME|FILE.json",
          "a model compiled in (dag-eval --list), or an IR file of `dagc ir`");
  cli.Option("--set", "",
             [&](const std::string& value) {
               o.settings.push_back(value);
               return true;
             })
      .Help("NAME=VALUE",
            "a parameter's value (repeatable; spec/cli.md#--set)");
  cli.Text("--output", &o.output)
      .Alias("-o")
      .Help("OUT.png",
            "the picture; its format is the extension (.png, .jpg, .bmp, .tif, "
            "...)");
  cli.Option("--size", "wants WxH, 16..8192 each, e.g. 640x480",
             [&](const std::string& value) {
               return dag::ParseSize(value, 16, 8192, &o.width, &o.height);
             })
      .Help("WxH", "the picture's size in pixels (default 640x480)");
  cli.Number("--yaw", "wants degrees", -kAny, kAny, &o.yaw)
      .Help("DEG",
            "turns the camera about the vertical axis (positive: towards +x)");
  cli.Number("--pitch", "wants degrees", -kAny, kAny, &o.pitch)
      .Help("DEG", "raises the camera (positive: from above)");
  cli.Flag("--wireframe", &o.wireframe)
      .Help("", "the triangles' edges over the shading");
  cli.Flag("--nodes", &o.nodes).Help("", "every normal node as a dot");
  cli.Flag("--landmarks", &o.landmarks)
      .Help("", "each landmark as a red dot with its name");
  cli.Text("--lod", &o.lod)
      .Help("NAME", "this level of detail's nodes as markers");
  if (const std::optional<int> stop = cli.Parse(argc, argv)) return *stop;
  if (o.model.empty()) return cli.Usage("--model is required");
  if (o.output.empty()) return cli.Usage("--output is required");
  // The format is the file's extension: one OpenCV cannot write is a usage
  // error, found before anything is computed.
  const std::string ext = dag::Extension(o.output);
  if (ext.empty() || !cv::haveImageWriter("x" + ext)) {
    return cli.Usage("--output " + o.output +
                     ": no image format has this extension (.png, .jpg, .bmp, "
                     ".tif, ...)");
  }

  try {
    dag::OutputFile out(o.output);  // checked before the work
    const std::unique_ptr<dag::Model> model = dag::ModelFromOption(o.model);
    const std::vector<double> q = dag::ParamsFromSettings(*model, o.settings);
    const int lod = o.lod.empty() ? -1 : dag::LodFromOption(*model, o.lod);
    const dag::Evaluation e = model->EvaluateAt(q, /*with_jacobian=*/false);
    if (!dag::AllFinite(e.positions.data(),
                        static_cast<int>(e.positions.size()))) {
      return cli.Fail(
          "the model is not finite at these parameters (a degenerate input "
          "such as a zero quaternion?)");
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
    std::vector<uchar> encoded;
    if (!cv::imencode(ext, renderer.image(), encoded)) {
      return cli.Fail("cannot encode the picture as " + ext);
    }
    out.Write(std::string_view(reinterpret_cast<const char*>(encoded.data()),
                               encoded.size()));
    out.Commit();
  } catch (const dag::UsageError& e) {
    return cli.Refuse(e.what());
  } catch (const std::exception& e) {
    return cli.Fail(e.what());
  }
  return dag::kExitOk;
}
