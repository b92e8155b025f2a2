#include "cli.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>

#include "dag/number.h"

namespace dag::face {

int Fail(const std::string& program, const std::string& message) {
  std::cerr << program << ": error: " << message << "\n";
  return 2;
}

bool ParseDouble(const std::string& text, double lo, double hi, double* value) {
  double v = 0.0;
  if (!dag::ParseFiniteNumber(text, &v) || v < lo || v > hi) return false;
  *value = v;
  return true;
}

bool ParseInt(const std::string& text, int lo, int hi, int* value) {
  double v = 0;
  if (!ParseDouble(text, lo, hi, &v) || v != std::floor(v)) return false;
  *value = static_cast<int>(v);
  return true;
}

bool ParseSize(const std::string& text, int* width, int* height) {
  const size_t x = text.find('x');
  return x != std::string::npos && ParseInt(text.substr(0, x), 16, 8192, width) &&
         ParseInt(text.substr(x + 1), 16, 8192, height);
}

bool ParseRange(const std::string& text, std::pair<int, int>* range) {
  const size_t colon = text.find(':');
  return colon != std::string::npos &&
         ParseInt(text.substr(0, colon), 0, 1 << 30, &range->first) &&
         ParseInt(text.substr(colon + 1), 0, 1 << 30, &range->second) &&
         range->first < range->second;
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  const size_t slash = path_.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : path_.substr(0, slash + 1);
  const std::string name = slash == std::string::npos ? path_ : path_.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : name.substr(dot);
  temp_ = dir + "." + name + ".part" + std::to_string(getpid()) + ext;
}

AtomicFile::~AtomicFile() {
  if (!committed_) std::remove(temp_.c_str());
}

void AtomicFile::Commit() {
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) {
    throw std::runtime_error(path_ + ": cannot write");
  }
  committed_ = true;
}

}  // namespace dag::face
