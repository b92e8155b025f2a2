// Mistakes the sanitizer tree must report (tests/sanitize/CMakeLists.txt): proof that
// its programs are built with the sanitizers and that a finding shows.
//   dag_sanitizer_canary overflow|signed|leak
#include <climits>
#include <cstdio>
#include <cstring>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  volatile int index = 4;  // volatile: the compiler cannot see the mistakes coming
  if (std::strcmp(argv[1], "overflow") == 0) {
    int* a = new int[4];
    std::memset(a, 0, (index + 1) * sizeof(int));  // one int past the end
    std::printf("%d\n", a[0]);
    delete[] a;
  } else if (std::strcmp(argv[1], "signed") == 0) {
    volatile int big = INT_MAX;
    std::printf("%d\n", big + index);  // signed overflow
  } else if (std::strcmp(argv[1], "leak") == 0) {
    int* lost = new int[index];
    lost[0] = 7;
    std::printf("%d\n", lost[0]);
    lost = nullptr;  // never freed
  } else {
    return 2;
  }
  return 0;
}
