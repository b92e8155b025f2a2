// Small command-line helpers of the face apps: one-line errors with exit
// status 2, number parsing, and output files that appear whole or not at all.
#ifndef DAG_APPS_FACE_CLI_H_
#define DAG_APPS_FACE_CLI_H_

#include <string>
#include <utility>

namespace dag::face {

// Prints "program: error: message" and returns 2 (the exit status of bad
// input).
int Fail(const std::string& program, const std::string& message);

bool ParseInt(const std::string& text, int lo, int hi, int* value);
bool ParseDouble(const std::string& text, double lo, double hi, double* value);
bool ParseSize(const std::string& text, int* width, int* height);  // "WxH"
bool ParseRange(const std::string& text, std::pair<int, int>* range);  // "A:B"

// An output file written under a temporary name in the same folder (same
// extension, so that writers that go by it still work) and renamed into place
// by Commit; removed if never committed. So a failed run leaves no half-written
// file behind.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }
  // Throws std::runtime_error when the rename fails.
  void Commit();

 private:
  std::string path_;
  std::string temp_;
  bool committed_ = false;
};

}  // namespace dag::face

#endif  // DAG_APPS_FACE_CLI_H_
