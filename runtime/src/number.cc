#include "dag/number.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <string>

namespace dag {

namespace {

// The decimal syntax of ReadNumber, nothing more.
bool IsDecimal(std::string_view t) {
  size_t i = 0;
  auto digits = [&] {
    const size_t start = i;
    while (i < t.size() && t[i] >= '0' && t[i] <= '9') ++i;
    return i > start;
  };
  if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
  if (i < t.size() && t[i] == '.') {
    ++i;
    if (!digits()) return false;
  } else {
    if (!digits()) return false;
    if (i < t.size() && t[i] == '.') {
      ++i;
      digits();
    }
  }
  if (i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
    ++i;
    if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
    if (!digits()) return false;
  }
  return i == t.size();
}

// nan, inf or infinity in any case after any signs, as dagc's
// `text.lstrip("+-").lower() in ("nan", "inf", "infinity")`.
bool IsNonFiniteWord(std::string_view t) {
  const size_t start = t.find_first_not_of("+-");
  if (start == std::string_view::npos) return false;
  std::string word(t.substr(start));
  for (char& c : word) c = static_cast<char>(std::tolower(c));
  return word == "nan" || word == "inf" || word == "infinity";
}

}  // namespace

NumberText ReadNumber(std::string_view text, double* value) {
  if (!IsDecimal(text)) {
    return IsNonFiniteWord(text) ? NumberText::kNonFinite
                                 : NumberText::kNotANumber;
  }
  // IsDecimal leaves nothing strtod would read differently (no spaces, no hex,
  // no words), and a string_view need not end in '\0'.
  const std::string copy(text);
  const double x = std::strtod(copy.c_str(), nullptr);
  if (!std::isfinite(x)) return NumberText::kNonFinite;
  *value = x;
  return NumberText::kFinite;
}

bool ParseFiniteNumber(std::string_view text, double* value) {
  return ReadNumber(text, value) == NumberText::kFinite;
}

bool ParseWholeNumber(std::string_view text, long long lo, long long hi,
                      long long* value) {
  double x = 0.0;
  if (!ParseFiniteNumber(text, &x) || x != std::floor(x) ||
      x < static_cast<double>(lo) || x > static_cast<double>(hi)) {
    return false;
  }
  *value = static_cast<long long>(x);
  return true;
}

}  // namespace dag
