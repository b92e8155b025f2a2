// The grid benchmark model (tests/bench/grid_model.py) evaluated by hand: what a
// programmer would write for it without dagc, to time the generated code against.
// Per node: scale by the static width, the three weighted translations, the jaw
// rotation about the x axis through the pivot, then the pose (normalised quaternion
// and translation); the Jacobian by hand, only the columns a node depends on.
//
//   handwritten_grid GRID.obj GRID_regions.csv     (compiled with the generated GRID.cc;
//                                                  GRID_HEADER and GRID_TYPE defined)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include GRID_HEADER

namespace {

struct Grid {
  int n = 0;
  std::vector<double> rest;                     // 3 per node
  std::vector<double> brow, left, right, jaw;   // weight per node (0: none)
};

Grid Load(const char* obj, const char* csv) {
  Grid g;
  std::ifstream o(obj);
  std::string line;
  while (std::getline(o, line)) {
    if (line.size() > 2 && line[0] == 'v' && line[1] == ' ') {
      std::istringstream in(line.substr(2));
      double x, y, z;
      in >> x >> y >> z;
      g.rest.insert(g.rest.end(), {x, y, z});
    }
  }
  g.n = static_cast<int>(g.rest.size() / 3);
  g.brow.assign(g.n, 0.0);
  g.left.assign(g.n, 0.0);
  g.right.assign(g.n, 0.0);
  g.jaw.assign(g.n, 0.0);
  std::ifstream c(csv);
  std::getline(c, line);  // index,brow,left,right,jaw
  while (std::getline(c, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    cells.resize(5);
    const int i = std::stoi(cells[0]);
    auto num = [](const std::string& s) { return s.empty() ? 0.0 : std::stod(s); };
    g.brow[i] = num(cells[1]);
    g.left[i] = num(cells[2]);
    g.right[i] = num(cells[3]);
    g.jaw[i] = num(cells[4]);
  }
  return g;
}

// q: width, brow, left, right, jaw, rot[4], t[3] (the grid model's order).
void Evaluate(const Grid& g, const double* q, double* pos, double* jac) {
  constexpr int P = 12;
  const double width = q[0], brow = q[1], left = q[2], right = q[3], jaw = q[4];
  const double w = q[5], x = q[6], y = q[7], z = q[8];
  const double n2 = w * w + x * x + y * y + z * z;
  const double M[9] = {w * w + x * x - y * y - z * z, 2 * (x * y - w * z),
                       2 * (x * z + w * y),           2 * (x * y + w * z),
                       w * w - x * x + y * y - z * z, 2 * (y * z - w * x),
                       2 * (x * z - w * y),           2 * (y * z + w * x),
                       w * w - x * x - y * y + z * z};
  const double dM[4][9] = {
      {2 * w, -2 * z, 2 * y, 2 * z, 2 * w, -2 * x, -2 * y, 2 * x, 2 * w},
      {2 * x, 2 * y, 2 * z, 2 * y, -2 * x, -2 * w, 2 * z, 2 * w, -2 * x},
      {-2 * y, 2 * x, 2 * w, 2 * x, 2 * y, 2 * z, -2 * w, 2 * z, -2 * y},
      {-2 * z, -2 * w, 2 * x, 2 * w, -2 * z, 2 * y, 2 * x, 2 * y, 2 * z}};
  const double qk[4] = {w, x, y, z};
  double R[9], dR[4][9];
  for (int i = 0; i < 9; ++i) R[i] = M[i] / n2;
  for (int k = 0; k < 4; ++k) {
    for (int i = 0; i < 9; ++i) dR[k][i] = (dM[k][i] - 2 * qk[k] * R[i]) / n2;
  }
  const double pivot_y = -20, pivot_z = -60;
  std::fill_n(jac, 3 * g.n * P, 0.0);
  for (int i = 0; i < g.n; ++i) {
    const double* r = &g.rest[3 * i];
    double p[3] = {width * r[0], width * r[1], width * r[2]};
    // Local Jacobian columns: width, brow, left, right, jaw (3 rows each).
    double J[5][3] = {{r[0], r[1], r[2]}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    bool has[5] = {true, false, false, false, false};
    if (const double wb = g.brow[i]) {
      p[1] += brow * wb * 8;
      p[2] += brow * wb;
      J[1][1] = wb * 8;
      J[1][2] = wb;
      has[1] = true;
    }
    if (const double wl = g.left[i]) {
      p[0] += left * wl * 6;
      p[1] += left * wl * 4;
      p[2] -= left * wl * 2;
      J[2][0] = wl * 6;
      J[2][1] = wl * 4;
      J[2][2] = -wl * 2;
      has[2] = true;
    }
    if (const double wr = g.right[i]) {
      p[0] -= right * wr * 6;
      p[1] += right * wr * 4;
      p[2] -= right * wr * 2;
      J[3][0] = -wr * 6;
      J[3][1] = wr * 4;
      J[3][2] = -wr * 2;
      has[3] = true;
    }
    if (const double wj = g.jaw[i]) {
      const double a = 0.3 * jaw * wj, c = std::cos(a), s = std::sin(a);
      const double vy = p[1] - pivot_y, vz = p[2] - pivot_z;
      p[1] = pivot_y + c * vy - s * vz;
      p[2] = pivot_z + s * vy + c * vz;
      for (int k = 0; k < 4; ++k) {
        if (!has[k]) continue;
        const double jy = J[k][1], jz = J[k][2];
        J[k][1] = c * jy - s * jz;
        J[k][2] = s * jy + c * jz;
      }
      J[4][1] = (-s * vy - c * vz) * 0.3 * wj;
      J[4][2] = (c * vy - s * vz) * 0.3 * wj;
      has[4] = true;
    }
    double* out = pos + 3 * i;
    double* row = jac + 3 * i * P;
    for (int a = 0; a < 3; ++a) {
      out[a] = R[3 * a] * p[0] + R[3 * a + 1] * p[1] + R[3 * a + 2] * p[2] + q[9 + a];
      for (int k = 0; k < 5; ++k) {
        if (has[k]) {
          row[a * P + k] = R[3 * a] * J[k][0] + R[3 * a + 1] * J[k][1] +
                           R[3 * a + 2] * J[k][2];
        }
      }
      for (int k = 0; k < 4; ++k) {
        row[a * P + 5 + k] =
            dR[k][3 * a] * p[0] + dR[k][3 * a + 1] * p[1] + dR[k][3 * a + 2] * p[2];
      }
      row[a * P + 9 + a] = 1.0;
    }
  }
}

template <typename F>
double Time(F f) {
  int reps = 0;
  const auto t0 = std::chrono::steady_clock::now();
  double elapsed = 0;
  do {
    f();
    ++reps;
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  } while (elapsed < 0.5);
  return elapsed / reps * 1e3;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) return 2;
  using M = GRID_TYPE;
  const Grid g = Load(argv[1], argv[2]);
  if (g.n != M::kNumNodes || M::kNumParams != 12) {
    std::fprintf(stderr, "grid mismatch: %d vs %d nodes\n", g.n, M::kNumNodes);
    return 1;
  }
  const double q[12] = {1.1, 0.3, -0.2, 0.4, 0.6, 0.9, 0.1, -0.2, 0.3, 5, -3, 100};
  const size_t rows = 3 * static_cast<size_t>(g.n);
  std::vector<double> p1(rows), j1(rows * 12), p2(rows), j2(rows * 12);
  Evaluate(g, q, p1.data(), j1.data());
  M::Evaluate(q, p2.data(), j2.data());
  double err = 0;
  for (size_t i = 0; i < rows; ++i) {
    err = std::max(err, std::abs(p1[i] - p2[i]) / std::max(1.0, std::abs(p1[i])));
  }
  for (size_t i = 0; i < rows * 12; ++i) {
    err = std::max(err, std::abs(j1[i] - j2[i]) / std::max(1.0, std::abs(j1[i])));
  }
  const double hand = Time([&] { Evaluate(g, q, p1.data(), j1.data()); });
  const double gen = Time([&] { M::Evaluate(q, p2.data(), j2.data()); });
  std::printf("%d nodes: hand-written %.4f ms, generated %.4f ms (ratio %.2f), "
              "max relative difference %.2g\n",
              g.n, hand, gen, gen / hand, err);
  return err < 1e-9 ? 0 : 1;
}
