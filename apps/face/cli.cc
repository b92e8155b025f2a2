#include "cli.h"

#include "dag/number.h"

namespace dag::face {

bool ParseRange(const std::string& text, std::pair<int, int>* range) {
  const size_t colon = text.find(':');
  long long a = 0, b = 0;
  if (colon == std::string::npos ||
      !dag::ParseWholeNumber(text.substr(0, colon), 0, 1 << 30, &a) ||
      !dag::ParseWholeNumber(text.substr(colon + 1), 0, 1 << 30, &b) ||
      a >= b) {
    return false;
  }
  *range = {static_cast<int>(a), static_cast<int>(b)};
  return true;
}

}  // namespace dag::face
