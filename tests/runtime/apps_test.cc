// dag-eval and dag-render as programs: exit codes, messages, outputs.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>

#include <array>
#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "test_paths.h"  // DAG_*: paths of the tests' files
#include "test_util.h"

namespace {

struct CommandResult {
  int status;
  std::string output;  // stdout and stderr
};

CommandResult RunCommand(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(
      popen((command + " 2>&1").c_str(), "r"), pclose);
  CommandResult run{-1, ""};
  if (!pipe) return run;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0)
    run.output.append(buf.data(), n);
  const int status = pclose(pipe.release());
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

const std::string kCube = dag_test::DataPath("cube_simple.json");

TEST(DagEvalTest, PrintsTheJsonAndExitsZero) {
  const CommandResult run = RunCommand(std::string(DAG_EVAL_BINARY) +
                                       " --model " + kCube + " --set width=2");
  EXPECT_EQ(run.status, 0) << run.output;
  // Compact JSON, one line, as dagc eval prints it.
  EXPECT_EQ(run.output.rfind("{\"model\": \"cube_simple\", \"params\": [", 0), 0u)
      << run.output;
  EXPECT_NE(run.output.find("\"q\": [2.0, "), std::string::npos);
  EXPECT_EQ(std::count(run.output.begin(), run.output.end(), '\n'), 1);
}

TEST(DagEvalTest, ErrorsAreMessagesWithExitOneOrTwoForUsage) {
  CommandResult run = RunCommand(std::string(DAG_EVAL_BINARY) + " --model " +
                                 kCube + " --set widht=2");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("no parameter 'widht'; did you mean 'width'?"),
            std::string::npos)
      << run.output;
  // A name no model is compiled in under is a usage error; a missing IR file
  // is not.
  run = RunCommand(std::string(DAG_EVAL_BINARY) + " --model no_such_model");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("no model 'no_such_model' is compiled in"),
            std::string::npos)
      << run.output;
  run = RunCommand(std::string(DAG_EVAL_BINARY) + " --model no_such_file.json");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("no_such_file.json"), std::string::npos)
      << run.output;
  run = RunCommand(std::string(DAG_EVAL_BINARY) + " --model " + kCube +
                   " --lod nope");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("its lods: front"), std::string::npos)
      << run.output;
  run = RunCommand(std::string(DAG_EVAL_BINARY) + " --bogus");
  EXPECT_EQ(run.status, 2);
  run = RunCommand(std::string(DAG_EVAL_BINARY) + " --model " + kCube +
                   " --lod front");
  EXPECT_EQ(run.status, 0) << run.output;
}

TEST(DagEvalTest, ANonFiniteModelIsReported) {
  const CommandResult run = RunCommand(
      std::string(DAG_EVAL_BINARY) + " --model " +
      dag_test::DataPath("all_kinds.json") +
      " --set 'q[0]=0' --set 'q[1]=0' --set 'q[2]=0' --set 'q[3]=0'");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("not finite"), std::string::npos) << run.output;
}

TEST(DagRenderTest, DrawsTheModel) {
  const std::string out = ::testing::TempDir() + "/dag_render_test.png";
  const CommandResult run = RunCommand(
      std::string(DAG_RENDER_BINARY) + " --model " + kCube + " --output " +
      out +
      " --size 160x120 --yaw 30 --pitch 20 --wireframe --nodes --landmarks");
  ASSERT_EQ(run.status, 0) << run.output;
  const cv::Mat image = cv::imread(out);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 160);
  EXPECT_EQ(image.rows, 120);
  const cv::Vec3b corner = image.at<cv::Vec3b>(0, 0);
  EXPECT_NE(image.at<cv::Vec3b>(60, 80), corner);  // the cube fills the centre
  std::remove(out.c_str());
}

TEST(DagRenderTest, DrawsALevelOfDetailsNodes) {
  const std::string plain = ::testing::TempDir() + "/dag_render_plain.png";
  const std::string lod = ::testing::TempDir() + "/dag_render_lod.png";
  const std::string base = std::string(DAG_RENDER_BINARY) +
                           " --model face --size 200x200 --output ";
  ASSERT_EQ(RunCommand(base + plain).status, 0);
  const CommandResult run = RunCommand(base + lod + " --lod coarse");
  ASSERT_EQ(run.status, 0) << run.output;
  const cv::Mat a = cv::imread(plain), b = cv::imread(lod);
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  EXPECT_GT(cv::norm(a, b, cv::NORM_L1), 0.0);  // the lod's nodes are drawn
  const CommandResult bad = RunCommand(base + lod + " --lod nope");
  EXPECT_EQ(bad.status, 2);  // a usage error
  EXPECT_NE(bad.output.find("no lod 'nope'"), std::string::npos) << bad.output;
  std::remove(plain.c_str());
  std::remove(lod.c_str());
}

TEST(DagRenderTest, BadArgumentsAreErrors) {
  EXPECT_EQ(
      RunCommand(std::string(DAG_RENDER_BINARY) + " --model " + kCube).status,
      2);
  EXPECT_EQ(RunCommand(std::string(DAG_RENDER_BINARY) + " --model " + kCube +
                       " --output /tmp/x.png --size 10")
                .status,
            2);
  const CommandResult run =
      RunCommand(std::string(DAG_RENDER_BINARY) + " --model " + kCube +
                 " --output /nonexistent/dir/x.png");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("cannot write"), std::string::npos) << run.output;
}

bool IsCharacterDevice(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

// The outputs of both programs as every program writes them (spec/cli.md,
// "Output files"): a device in place, a full one an error, -o as --output.
TEST(AppsOutputTest, DevicesAreWrittenInPlaceAndAFullOneIsAnError) {
  const std::string eval = std::string(DAG_EVAL_BINARY) + " --model " + kCube;
  CommandResult run = RunCommand(eval + " -o /dev/null");
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_TRUE(IsCharacterDevice("/dev/null"));
  run = RunCommand(eval + " -o /dev/full");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.output, "dag-eval: error: cannot write /dev/full: No space left on device\n");
  EXPECT_TRUE(IsCharacterDevice("/dev/full"));

  // dag-render's format is the name's extension: a link named .png to the device.
  const std::string dir = ::testing::TempDir() + "/apps_output_devices";
  std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  ASSERT_EQ(symlink("/dev/full", (dir + "/full.png").c_str()), 0);
  ASSERT_EQ(symlink("/dev/null", (dir + "/null.png").c_str()), 0);
  const std::string render = std::string(DAG_RENDER_BINARY) + " --model " + kCube + " --size 32x32";
  run = RunCommand(render + " -o " + dir + "/full.png");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("No space left on device"), std::string::npos) << run.output;
  EXPECT_TRUE(IsCharacterDevice("/dev/full"));  // it used to be deleted
  run = RunCommand(render + " --output " + dir + "/null.png");
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_TRUE(IsCharacterDevice("/dev/null"));
  // dag-eval's -o writes a file, whole; nothing else is left in the folder.
  run = RunCommand(eval + " -o " + dir + "/cube.json");
  EXPECT_EQ(run.status, 0) << run.output;
  std::ifstream json(dir + "/cube.json");
  std::string first;
  std::getline(json, first);
  EXPECT_EQ(first.rfind("{\"model\": \"cube_simple\"", 0), 0u);
  run = RunCommand("ls -A " + dir);
  EXPECT_EQ(run.output, "cube.json\nfull.png\nnull.png\n");
}

TEST(AppsOutputTest, HelpDescribesEveryOptionAndVersionIsOneLine) {
  for (const std::string program : {DAG_EVAL_BINARY, DAG_RENDER_BINARY}) {
    CommandResult run = RunCommand(program + " --help");
    EXPECT_EQ(run.status, 0);
    EXPECT_NE(run.output.find("\noptions:\n"), std::string::npos) << run.output;
    EXPECT_NE(run.output.find("  -o, --output "), std::string::npos) << run.output;
    run = RunCommand(program + " --version");
    EXPECT_EQ(run.status, 0);
    EXPECT_EQ(std::count(run.output.begin(), run.output.end(), '\n'), 1) << run.output;
  }
}

}  // namespace
