// dag::OutputFile: the one way every program writes an output (spec/cli.md,
// "Output files"), on the paths that used to destroy or lose things: a
// device, a full device, a FIFO with its reader, a symlink, a missing
// directory, an interrupted run.
#include "dag/output_file.h"

#include <dirent.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <climits>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

// A fresh, empty directory of the test's own.
std::string TestDir() {
  const std::string dir =
      ::testing::TempDir() + "/output_file_" +
      ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::system(("rm -rf '" + dir + "'").c_str());
  mkdir(dir.c_str(), 0755);
  return dir;
}

std::vector<std::string> Files(const std::string& dir) {
  std::vector<std::string> names;
  DIR* d = opendir(dir.c_str());
  while (dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name != "." && name != "..") names.push_back(name);
  }
  closedir(d);
  return names;
}

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool IsCharacterDevice(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

TEST(OutputFileTest, ARegularFileIsReplacedWholeAndKeepsItsMode) {
  const std::string dir = TestDir(), path = dir + "/out.json";
  std::ofstream(path) << "old\n";
  chmod(path.c_str(), 0640);
  {
    dag::OutputFile out(path);
    EXPECT_FALSE(out.in_place());
    out.Write("new ");
    EXPECT_EQ(Read(path), "old\n");    // not yet
    EXPECT_EQ(Files(dir).size(), 2u);  // the temporary beside it
    out.Write("text\n");
    out.Commit();
  }
  EXPECT_EQ(Read(path), "new text\n");
  EXPECT_EQ(Files(dir), std::vector<std::string>{"out.json"});
  struct stat st;
  stat(path.c_str(), &st);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
}

TEST(OutputFileTest, NotCommittedLeavesTheOldFileAndNothingElse) {
  const std::string dir = TestDir(), path = dir + "/out.json";
  std::ofstream(path) << "old\n";
  {
    dag::OutputFile out(path);
    out.Write("half");
  }
  EXPECT_EQ(Read(path), "old\n");
  EXPECT_EQ(Files(dir), std::vector<std::string>{"out.json"});
}

TEST(OutputFileTest, DevNullStaysADevice) {
  ASSERT_TRUE(IsCharacterDevice("/dev/null"));
  dag::OutputFile out("/dev/null");
  EXPECT_TRUE(out.in_place());
  EXPECT_EQ(out.WriterPath(), "/dev/null");
  out.Write("anything");
  out.Commit();
  EXPECT_TRUE(IsCharacterDevice("/dev/null"));
}

TEST(OutputFileTest, AFullDeviceIsAnErrorAndStaysADevice) {
  try {
    dag::WriteOutputFile("/dev/full", "x");
    FAIL() << "no error";
  } catch (const dag::OutputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "cannot write /dev/full: No space left on device");
  }
  EXPECT_TRUE(IsCharacterDevice("/dev/full"));
}

TEST(OutputFileTest, AFifoIsWrittenInPlaceForItsReader) {
  const std::string dir = TestDir(), fifo = dir + "/fifo.json";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // Held open for reading and writing meanwhile, so that the reader never
  // waits for a writer that does not come (a FIFO replaced by a file): it sees
  // the end of the data once the output and this end are closed.
  const int keep = open(fifo.c_str(), O_RDWR);
  ASSERT_GE(keep, 0);
  const int read_end = open(fifo.c_str(), O_RDONLY);  // read by the thread
  ASSERT_GE(read_end, 0);
  std::string got;
  std::thread reader([&] {
    char buffer[256];
    ssize_t n;
    while ((n = read(read_end, buffer, sizeof buffer)) > 0) got.append(buffer, n);
  });
  dag::WriteOutputFile(fifo, "{\"a\": 1}\n");
  close(keep);
  reader.join();
  close(read_end);
  EXPECT_EQ(got, "{\"a\": 1}\n");
  struct stat st;
  ASSERT_EQ(lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_EQ(Files(dir), std::vector<std::string>{"fifo.json"});
}

TEST(OutputFileTest, ASymlinkIsFollowedAndStays) {
  const std::string dir = TestDir();
  std::ofstream(dir + "/target.json") << "old\n";
  ASSERT_EQ(symlink("target.json", (dir + "/link.json").c_str()), 0);
  dag::WriteOutputFile(dir + "/link.json", "new\n");
  char link[256] = {};
  ASSERT_GT(readlink((dir + "/link.json").c_str(), link, sizeof link - 1), 0);
  EXPECT_STREQ(link, "target.json");
  EXPECT_EQ(Read(dir + "/target.json"), "new\n");
  EXPECT_EQ(Files(dir).size(), 2u);
  // A link to a device writes the device in place.
  ASSERT_EQ(symlink("/dev/null", (dir + "/null.png").c_str()), 0);
  {
    dag::OutputFile to_null(dir + "/null.png");
    EXPECT_TRUE(to_null.in_place());
    // A writer that goes by the extension gets it, and the device.
    const std::string writer_path = to_null.WriterPath();
    EXPECT_EQ(dag::Extension(writer_path), ".png");
    char real[256] = {};
    ASSERT_NE(realpath(writer_path.c_str(), real), nullptr);
    EXPECT_STREQ(real, "/dev/null");
    to_null.Commit();
    EXPECT_NE(access(writer_path.c_str(), F_OK), 0);  // the link is gone
  }
  EXPECT_TRUE(IsCharacterDevice("/dev/null"));
}

TEST(OutputFileTest, BadPathsFailAtOnceWithOneLine) {
  const std::string dir = TestDir();
  auto message = [](const std::string& path) {
    try {
      dag::OutputFile out(path);
    } catch (const dag::OutputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("/nonexistent/t.json"),
            "cannot write /nonexistent/t.json: no directory /nonexistent");
  EXPECT_EQ(message(dir), "cannot write " + dir + ": Is a directory");
  std::ofstream(dir + "/file") << "x";
  EXPECT_EQ(message(dir + "/file/t.json"),
            "cannot write " + dir + "/file/t.json: Not a directory");
  EXPECT_EQ(message(""), "an output needs a file name");
  EXPECT_EQ(Files(dir), std::vector<std::string>{"file"});
}

TEST(OutputFileTest, DashIsStandardOutput) {
  dag::OutputFile out("-");
  EXPECT_TRUE(out.is_stdout());
  EXPECT_TRUE(out.in_place());
}

TEST(OutputFileTest, AWriterByNameGetsATemporaryWithTheExtension) {
  const std::string dir = TestDir(), path = dir + "/video.avi";
  dag::OutputFile out(path);
  const std::string temp = out.WriterPath();
  EXPECT_EQ(dag::Extension(temp), ".avi");
  EXPECT_EQ(temp.find(dir + "/.video.avi.part"), 0u) << temp;
  std::ofstream(temp) << "frames";
  out.Commit();
  EXPECT_EQ(Read(path), "frames");
  EXPECT_EQ(Files(dir), std::vector<std::string>{"video.avi"});
}

// SIGINT (and SIGTERM) while an output is being written: the program ends as
// the signal ends it, and no ".NAME.partPID" is left behind.
TEST(OutputFileTest, AnInterruptedProgramLeavesNoTemporary) {
  for (int sig : {SIGINT, SIGTERM}) {
    const std::string dir = TestDir();
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      dag::OutputFile text(dir + "/track.jsonl"), video(dir + "/overlay.avi");
      text.Write("a line\n");
      std::ofstream(video.WriterPath()) << "a frame";
      raise(sig);
      _exit(0);  // not reached
    }
    int status = 0;
    waitpid(child, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << status;
    EXPECT_EQ(Files(dir), std::vector<std::string>{}) << sig;
  }
}

TEST(ExtensionTest, LowerCaseWithTheDot) {
  EXPECT_EQ(dag::Extension("a/b.PNG"), ".png");
  EXPECT_EQ(dag::Extension("a.b/c"), "");
  EXPECT_EQ(dag::Extension(".hidden"), "");
  EXPECT_EQ(dag::Extension("/dev/null"), "");
}

}  // namespace
