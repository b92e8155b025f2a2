// Paths the tests read, written relative to the test program's own directory
// (build/bin) by dag_test_paths() in tests/CMakeLists.txt, so that no compile
// command and no source holds an absolute path of the checkout: ccache then
// serves another clone of the same sources (CI's fresh one) from its cache.
#ifndef DAG_TESTS_TEST_PATHS_H_
#define DAG_TESTS_TEST_PATHS_H_

#include <unistd.h>

#include <climits>
#include <stdexcept>
#include <string>

namespace dag_test {

// The directory of the running program.
inline const std::string& ProgramDir() {
  static const std::string dir = [] {
    char buffer[PATH_MAX];
    const ssize_t n = ::readlink("/proc/self/exe", buffer, sizeof(buffer) - 1);
    if (n <= 0) throw std::runtime_error("cannot read /proc/self/exe");
    const std::string path(buffer, static_cast<size_t>(n));
    return path.substr(0, path.rfind('/'));
  }();
  return dir;
}

// `path` as it is when absolute, else under ProgramDir().
inline std::string FromProgramDir(const std::string& path) {
  return !path.empty() && path[0] == '/' ? path : ProgramDir() + "/" + path;
}

}  // namespace dag_test

#endif  // DAG_TESTS_TEST_PATHS_H_
