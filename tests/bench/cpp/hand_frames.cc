// models/hand's frames and nodes (hand_frames.h), in the order and with the formulas of
// models/hand/hand.dag, from its CSV files.
#include "hand_frames.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#ifndef HAND_MODEL_DIR
#error "compile with -DHAND_MODEL_DIR=\"path/to/models/hand\""
#endif

namespace hand_frames {
namespace {

// A CSV file's numeric columns, by header name, one value per data row.
class Table {
 public:
  explicit Table(const std::string& path) : path_(path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot be read");
    std::string line;
    if (!std::getline(in, line)) throw std::runtime_error(path + ": empty");
    const std::vector<std::string> header = Split(line);
    std::vector<std::vector<double>> cols(header.size());
    int row = 1;
    while (std::getline(in, line)) {
      ++row;
      if (line.empty() || line == "\r") continue;
      const std::vector<std::string> cells = Split(line);
      if (cells.size() != header.size())
        throw std::runtime_error(path + ":" + std::to_string(row) + ": " +
                                 std::to_string(cells.size()) + " cells, the header has " +
                                 std::to_string(header.size()));
      for (size_t c = 0; c < cells.size(); ++c) {
        char* end = nullptr;
        const double v = std::strtod(cells[c].c_str(), &end);
        // text columns (names) are kept as NaN: only numeric columns are read
        cols[c].push_back(end != cells[c].c_str() && *end == '\0' ? v : NAN);
      }
    }
    for (size_t c = 0; c < header.size(); ++c) columns_[header[c]] = cols[c];
  }

  double operator()(const std::string& column, size_t row) const {
    auto it = columns_.find(column);
    if (it == columns_.end()) throw std::runtime_error(path_ + ": no column '" + column + "'");
    if (row >= it->second.size() || std::isnan(it->second[row]))
      throw std::runtime_error(path_ + ": column '" + column + "' has no number in row " +
                               std::to_string(row));
    return it->second[row];
  }

 private:
  static std::vector<std::string> Split(std::string line) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> out;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) out.push_back(cell);
    return out;
  }

  std::string path_;
  std::map<std::string, std::vector<double>> columns_;
};

struct Vec {
  double x, y, z;
};
Vec operator-(Vec a, Vec b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec Cross(Vec a, Vec b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Vec Normalize(Vec a) {
  const double n = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
  return {a.x / n, a.y / n, a.z / n};
}

}  // namespace

const char* ModelDir() { return HAND_MODEL_DIR; }

Hand Load(const std::string& dir) {
  const Table digits(dir + "/hand_digits.csv"), palm_table(dir + "/hand_palm.csv"),
      joints(dir + "/hand_joints.csv"), forearm_table(dir + "/hand_forearm.csv");
  Hand h;
  auto add = [&](std::string name, int parent, Vec offset, int axis, std::vector<Term> angle) {
    Frame f{std::move(name), parent, {offset.x, offset.y, offset.z},
            {1, 0, 0, 0, 1, 0, 0, 0, 1}, false, axis, std::move(angle)};
    h.frames.push_back(f);
    return static_cast<int>(h.frames.size()) - 1;
  };
  const int forearm = add("forearm", -1, {0, 0, 0}, -1, {});

  // The wrist: pitch about its x axis (palmwards: -angle(20)), then yaw about z.
  const Vec wrist_at{joints("x", 0), joints("y", 0), joints("z", 0)};
  const int pitch = add("wrist", forearm, wrist_at, 0, {{20, -1.0, -1}});
  const int palm = add("palm", pitch, {0, 0, 0}, 2, {{21, 1.0, -1}});

  // The arch: arch[a] turns about its y axis through arch_point by a/2 * angle(19).
  const Vec arch_point{joints("x", 1), joints("y", 1), joints("z", 1)};
  int arch[3] = {palm, -1, -1};
  for (int a = 1; a < 3; ++a)
    arch[a] = add("arch[" + std::to_string(a) + "]", palm, arch_point, 1, {{19, 0.5 * a, -1}});

  // abduction(j) = angle(sensor j) + cross[2j] angle(MCP beside) + cross[2j+1] angle(...)
  const int abduction_sensor[4] = {3, 10, 14, 18};
  const int abduction_beside[4][2] = {{1, 4}, {4, 7}, {7, 11}, {11, 15}};
  auto abduction = [&](int j, double sign, std::vector<Term>* terms) {
    terms->push_back({abduction_sensor[j], sign, -1});
    terms->push_back({abduction_beside[j][0], sign, kCross + 2 * j});
    terms->push_back({abduction_beside[j][1], sign, kCross + 2 * j + 1});
  };
  const int joint_sensor[5][3] = {{0, 1, 2}, {4, 5, 6}, {7, 8, 9}, {11, 12, 13}, {15, 16, 17}};
  const int digit_palm[5] = {0, 0, 0, 1, 2};

  int base[5], segment[5][3];
  for (int d = 0; d < 5; ++d) {
    const std::string nm = "[" + std::to_string(d) + "]";
    const int a = digit_palm[d];
    const Vec b{digits("x", d), digits("y", d), digits("z", d)};
    const int rest = add("rest" + nm, arch[a], a == 0 ? b : b - arch_point, -1, {});
    // the thumb rolls across the palm first, about its y axis
    const int rolled = d == 0 ? add("rolled" + nm, rest, {0, 0, 0}, 1, {{0, -1.0, -1}}) : rest;
    int spread_base = rolled;
    if (d != 2) {
      const double sign = d <= 1 ? 1.0 : -1.0;
      std::vector<Term> spread;
      if (d == 0) abduction(0, sign, &spread);
      if (d == 1) abduction(1, sign, &spread);
      if (d >= 3) abduction(2, sign, &spread);
      if (d == 4) abduction(3, sign, &spread);
      spread_base = add("spread" + nm, rolled, {0, 0, 0}, 2, spread);
    }
    // the digit's own axes: y along it, z out of the pad, x = y cross pad direction
    const Vec Y = Normalize({digits("dir_x", d), digits("dir_y", d), digits("dir_z", d)});
    const Vec X = Normalize(Cross(Y, {digits("pad_x", d), digits("pad_y", d), digits("pad_z", d)}));
    const Vec Z = Cross(X, Y);
    base[d] = add("base" + nm, spread_base, {0, 0, 0}, -1, {});
    const double M[9] = {X.x, Y.x, Z.x, X.y, Y.y, Z.y, X.z, Y.z, Z.z};
    std::copy(M, M + 9, h.frames[base[d]].M);
    h.frames[base[d]].has_M = true;
    // MCP (a finger's; the thumb's metacarpal has none), PIP/MCP, DIP/IP; a finger's
    // DIP also follows its PIP by dip_coupling
    const int* js = joint_sensor[d];
    segment[d][0] = d == 0 ? base[d]
                           : add("segment" + nm + "[0]", base[d], {0, 0, 0}, 0, {{js[0], 1.0, -1}});
    segment[d][1] = add("segment" + nm + "[1]", segment[d][0], {0, digits("len0", d), 0}, 0,
                        {{js[1], 1.0, -1}});
    std::vector<Term> dip{{js[2], 1.0, -1}};
    if (d > 0) dip.push_back({js[1], 1.0, kDipCoupling});
    segment[d][2] = add("segment" + nm + "[2]", segment[d][1], {0, digits("len1", d), 0}, 0, dip);
  }

  // Nodes, in the output order of hand.dag: forearm_skin[2][8], palm_skin[2][3][6],
  // skin[5][5][8], tip[5].
  double ring_cos[8], ring_sin[8];
  for (int k = 0; k < 8; ++k) {
    ring_cos[k] = std::cos(45.0 * k * M_PI / 180.0);
    ring_sin[k] = std::sin(45.0 * k * M_PI / 180.0);
  }
  auto one = [&](int frame, Vec l) { h.nodes.push_back({{frame, 1.0, {l.x, l.y, l.z}}}); };
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 8; ++k)
      one(forearm, {ring_cos[k] * forearm_table("half_width", r), forearm_table("y", r),
                    ring_sin[k] * forearm_table("half_thickness", r)});
  for (int s = 0; s < 2; ++s)
    for (int i = 0; i < 18; ++i) {
      const int a = static_cast<int>(palm_table("frame", i));
      if (a < 0 || a > 2) throw std::runtime_error(dir + "/hand_palm.csv: frame not 0, 1 or 2");
      const Vec p{palm_table("x", i), palm_table("y", i),
                  palm_table(s == 0 ? "dorsal" : "palmar", i)};
      one(arch[a], a == 0 ? p : p - arch_point);
    }
  for (int d = 0; d < 5; ++d) {
    const double width[4] = {digits("width0", d), digits("width1", d), digits("width2", d),
                             digits("width3", d)};
    const double len[3] = {digits("len0", d), digits("len1", d), digits("len2", d)};
    const double thickness = digits("thickness", d);
    auto ring = [&](int frame, double weight, double w, double v, int k) {
      return NodeTerm{frame, weight, {ring_cos[k] * w / 2, v, ring_sin[k] * thickness * w / 2}};
    };
    for (int r = 0; r < 5; ++r)
      for (int k = 0; k < 8; ++k) {
        if (r == 0)
          h.nodes.push_back({ring(base[d], 0.5, width[0], 0, k),
                             ring(segment[d][0], 0.5, width[0], 0, k)});
        else if (r < 3)
          h.nodes.push_back({ring(segment[d][r - 1], 0.5, width[r], len[r - 1], k),
                             ring(segment[d][r], 0.5, width[r], 0, k)});
        else if (r == 3)
          h.nodes.push_back({ring(segment[d][2], 1.0, width[3], 0.6 * len[2], k)});
        else
          h.nodes.push_back({ring(segment[d][2], 1.0, 0.75 * width[3], 0.9 * len[2], k)});
      }
  }
  for (int d = 0; d < 5; ++d) one(segment[d][2], {0, digits("len2", d), 0});
  return h;
}

}  // namespace hand_frames
