// Output files named on a command line: the one way every program of the
// project writes them (spec/cli.md, "Output files").
//   - "-" is standard output.
//   - A regular file, or a path that does not exist yet, is written under a
//     temporary name beside it (".NAME.partPID.EXT": the same extension, for
//     writers that go by it) and renamed over it when the output is whole, so
//     a failed or interrupted run leaves the old file, or nothing, behind.
//   - Anything else that exists (a character device such as /dev/null, a
//     FIFO) is written in place: a rename would replace the node itself.
//   - A symlink is followed and its target written as above; the link stays.
// The path is checked when the OutputFile is made, before the program's work:
// a missing directory, a directory, a file or folder that may not be written
// is an OutputError then, not after a long run.
#ifndef DAG_OUTPUT_FILE_H_
#define DAG_OUTPUT_FILE_H_

#include <stdexcept>
#include <string>
#include <string_view>

namespace dag {

// One line that names the path and what is wrong with it.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class OutputFile {
 public:
  // Resolves and checks `path`; throws OutputError.
  explicit OutputFile(std::string path);
  // Removes the temporary unless Commit() succeeded.
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  // As the user gave it.
  const std::string& path() const { return path_; }
  bool is_stdout() const { return kind_ == Kind::kStdout; }
  // Written where it is (a device, a FIFO, standard output), not renamed.
  bool in_place() const { return kind_ != Kind::kRename; }

  // For a writer that opens the file by name itself (cv::VideoWriter): the
  // name to give it -- the temporary (removed on SIGINT, SIGTERM and SIGHUP
  // until Commit) or, in place, the target (through a symlink in $TMPDIR
  // named with the extension of path(), when the target's name lacks it:
  // "overlay.avi" -> /dev/null). Not for standard output.
  const std::string& WriterPath();
  // Appends `bytes` (opening the file on the first call). Throws OutputError
  // when the write fails (a full disk, /dev/full).
  void Write(std::string_view bytes);
  // Ends the output: closes it and renames the temporary over the target.
  // Throws OutputError; then nothing new is left at the path.
  void Commit();

 private:
  enum class Kind { kStdout, kInPlace, kRename };
  void Open();
  [[noreturn]] void Fail(const std::string& what, int error);

  std::string path_;
  std::string target_;  // the path after following symlinks
  std::string temp_;    // kRename: the temporary beside the target
  std::string link_;    // kInPlace: a symlink to it for WriterPath
  Kind kind_ = Kind::kRename;
  int mode_ = -1;  // an existing target's permission bits, kept
  int fd_ = -1;
  int slot_ = -1;  // in the table of temporaries removed on a signal
  bool committed_ = false;
};

// Checks `path` as OutputFile does (throws OutputError), for an output written
// later by other means (dag::glove::WriteCalibration).
void CheckOutputFile(const std::string& path);

// The whole of `bytes` to `path` as OutputFile writes it.
void WriteOutputFile(const std::string& path, std::string_view bytes);

// The extension of `path`'s file name, lower case, with its dot ("" if none).
std::string Extension(const std::string& path);

}  // namespace dag

#endif  // DAG_OUTPUT_FILE_H_
