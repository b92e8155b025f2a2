// One process per model: checks every registered evaluator against dagc's dense
// Evaluate on the same parameter vectors (and, when it is linked, against the interpreted
// DAG too: a second reference that does not share dagc's back end), then times them in
// interleaved rounds (below). Prints a JSON object on stdout.
//
//   bench_harness --ir MODEL.json --params PARAMS.txt [--seconds S] [--max-calls N]
//                 [--check-vectors K] [--rounds R]
// PARAMS.txt: one parameter vector per line (P numbers).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench.h"

namespace bench {
ModelInfo& Model() {
  static ModelInfo info;
  return info;
}
std::vector<Variant>& Registry() {
  static std::vector<Variant> registry;
  return registry;
}
}  // namespace bench

namespace {
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Relative difference of `a` to the reference `r` (n values, stride apart): each
// difference is divided by the larger of |r_i| and 1e-6 of the largest |r| of the
// array, so entries that are zero up to rounding do not count as relative errors.
double MaxRelDiff(const double* a, const double* r, size_t n, size_t stride) {
  double scale = 0.0;
  for (size_t i = 0; i < n; ++i) scale = std::max(scale, std::fabs(r[i * stride]));
  const double floor = std::max(1e-6 * scale, 1e-300);
  double worst = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double x = a[i * stride], y = r[i * stride];
    if (!std::isfinite(x) || !std::isfinite(y)) {
      if (!(x == y)) return HUGE_VAL;
      continue;
    }
    worst = std::max(worst, std::fabs(x - y) / std::max(std::fabs(y), floor));
  }
  return worst;
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
      continue;
    }
    out += c;
  }
  return out + "\"";
}

struct Result {
  double init_s = 0.0;
  double max_rel_diff = 0.0;
  double max_rel_diff_interpreted = 0.0;  // against the interpreted DAG, when linked
  std::vector<double> call_us;    // every timed call
  std::vector<double> round_us;   // each round's median call
  double checked = 0;
  std::string error;
};
}  // namespace

int main(int argc, char** argv) {
  std::string params_path;
  double seconds = 1.0;
  long max_calls = 2000;
  int check_vectors = 16;
  int rounds = 7;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "missing value after %s\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--ir") {
      bench::Model().ir_path = next();
    } else if (a == "--params") {
      params_path = next();
    } else if (a == "--seconds") {
      seconds = std::atof(next().c_str());
    } else if (a == "--max-calls") {
      max_calls = std::atol(next().c_str());
    } else if (a == "--check-vectors") {
      check_vectors = std::atoi(next().c_str());
    } else if (a == "--rounds") {
      rounds = std::max(1, std::atoi(next().c_str()));
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  const auto& info = bench::Model();
  const size_t P = info.num_params, N = info.num_nodes;
  std::vector<std::vector<double>> qs;
  {
    std::ifstream in(params_path);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::vector<double> q;
      double x;
      while (ls >> x) q.push_back(x);
      if (q.empty()) continue;
      if (q.size() != P) {
        std::fprintf(stderr, "%s: %zu values on a line, the model has %zu parameters\n",
                     params_path.c_str(), q.size(), P);
        return 2;
      }
      qs.push_back(q);
    }
  }
  if (qs.empty()) {
    std::fprintf(stderr, "no parameter vectors in '%s'\n", params_path.c_str());
    return 2;
  }
  bench::Model().first_q = qs[0];

  auto& reg = bench::Registry();
  const bench::Variant* ref = nullptr;
  for (const auto& v : reg)
    if (v.tool == "dagc" && v.variant == "dense") ref = &v;
  if (ref == nullptr) {
    std::fprintf(stderr, "no dagc dense evaluator linked\n");
    return 2;
  }
  std::vector<Result> results(reg.size());
  for (size_t t = 0; t < reg.size(); ++t) {
    if (!reg[t].init) continue;
    auto t0 = Clock::now();
    try {
      reg[t].init();
    } catch (const std::exception& e) {
      results[t].error = std::string("init: ") + e.what();
    }
    results[t].init_s = Seconds(t0, Clock::now());
  }

  // The second reference, independent of dagc's back end: the interpreted DAG.
  int ref2 = -1;
  for (size_t t = 0; t < reg.size(); ++t)
    if (reg[t].tool == "interpreted" && reg[t].variant == "dense" && results[t].error.empty())
      ref2 = static_cast<int>(t);
  const size_t np = 3 * N, nj = 3 * N * P;
  std::vector<double> pos_ref(np), jac_ref(nj), pos(np), jac(nj);
  std::vector<double> pos_ref2(ref2 >= 0 ? np : 0), jac_ref2(ref2 >= 0 ? nj : 0);
  // Agreement with dagc's dense Evaluate: positions, and each Jacobian column.
  const int nk = std::min<int>(check_vectors, static_cast<int>(qs.size()));
  for (int k = 0; k < nk; ++k) {
    ref->eval(qs[k].data(), pos_ref.data(), jac_ref.data());
    if (ref2 >= 0) reg[ref2].eval(qs[k].data(), pos_ref2.data(), jac_ref2.data());
    for (size_t t = 0; t < reg.size(); ++t) {
      const auto& v = reg[t];
      auto& r = results[t];
      if (!r.error.empty()) continue;
      std::fill(pos.begin(), pos.end(), NAN);
      std::fill(jac.begin(), jac.end(), NAN);
      std::vector<double> values;
      try {
        if (v.sparse) {
          values.assign(v.nonzeros, NAN);
          v.eval(qs[k].data(), pos.data(), values.data());
          std::fill(jac.begin(), jac.end(), 0.0);
          for (size_t row = 0; row < np; ++row)
            for (int e = v.row_start[row]; e < v.row_start[row + 1]; ++e)
              jac[row * P + v.cols[e]] = values[e];
        } else {
          v.eval(qs[k].data(), pos.data(), jac.data());
        }
      } catch (const std::exception& e) {
        r.error = std::string("eval: ") + e.what();
        continue;
      }
      double d = MaxRelDiff(pos.data(), pos_ref.data(), np, 1);
      for (size_t c = 0; c < P; ++c)
        d = std::max(d, MaxRelDiff(jac.data() + c, jac_ref.data() + c, np, P));
      r.max_rel_diff = std::max(r.max_rel_diff, d);
      if (ref2 >= 0) {
        double d2 = MaxRelDiff(pos.data(), pos_ref2.data(), np, 1);
        for (size_t c = 0; c < P; ++c)
          d2 = std::max(d2, MaxRelDiff(jac.data() + c, jac_ref2.data() + c, np, P));
        r.max_rel_diff_interpreted = std::max(r.max_rel_diff_interpreted, d2);
      }
      r.checked += 1;
    }
  }
  std::vector<double>().swap(pos_ref);
  std::vector<double>().swap(jac_ref);
  std::vector<double>().swap(pos_ref2);
  std::vector<double>().swap(jac_ref2);

  // Timing in interleaved rounds (A B C ... A B C ...), each evaluator warmed up first
  // and one whole round run and dropped: a change of the machine's speed during the run
  // (another process, the clock's frequency) then falls on every evaluator alike, not
  // on whichever was being timed, so ratios to dagc's dense row hold from run to run.
  // A round gives each evaluator seconds / rounds (at least 3 calls, at most
  // max_calls / rounds); its figure is the median of its single calls, and an
  // evaluator's figure is the median of its rounds, their spread
  // ((slowest - fastest round) / that median) printed beside it.
  std::vector<std::vector<double>> out_j(reg.size());
  std::vector<size_t> next_q(reg.size(), 0);
  auto call = [&](size_t t) {
    const auto& v = reg[t];
    v.eval(qs[next_q[t]].data(), pos.data(), out_j[t].data());
    next_q[t] = (next_q[t] + 1) % qs.size();
  };
  for (size_t t = 0; t < reg.size(); ++t) {
    if (!results[t].error.empty()) continue;
    out_j[t].resize(reg[t].sparse ? static_cast<size_t>(reg[t].nonzeros) : nj);
    auto w0 = Clock::now();
    for (int i = 0; i < 3 || Seconds(w0, Clock::now()) < 0.1 * seconds; ++i) {
      call(t);
      if (i >= 1000) break;
    }
  }
  const double slice = seconds / rounds;
  const long calls_per_round = std::max(3L, max_calls / rounds);
  for (int round = -1; round < rounds; ++round) {  // round -1: the warm-up round
    for (size_t t = 0; t < reg.size(); ++t) {
      auto& r = results[t];
      if (!r.error.empty()) continue;
      std::vector<double> us;
      auto s0 = Clock::now();
      while (static_cast<long>(us.size()) < 3 ||
             (static_cast<long>(us.size()) < calls_per_round &&
              Seconds(s0, Clock::now()) < slice)) {
        auto c0 = Clock::now();
        call(t);
        auto c1 = Clock::now();
        us.push_back(1e6 * Seconds(c0, c1));
      }
      if (round < 0) continue;
      r.call_us.insert(r.call_us.end(), us.begin(), us.end());
      std::sort(us.begin(), us.end());
      const size_t n = us.size();
      r.round_us.push_back(n % 2 ? us[n / 2] : 0.5 * (us[n / 2 - 1] + us[n / 2]));
    }
  }

  std::printf("{\"num_params\": %zu, \"num_nodes\": %zu, \"vectors\": %zu, \"results\": [",
              P, N, qs.size());
  for (size_t t = 0; t < reg.size(); ++t) {
    const auto& v = reg[t];
    auto& r = results[t];
    std::printf("%s\n {\"tool\": %s, \"variant\": %s, \"init_s\": %s", t ? "," : "",
                JsonString(v.tool).c_str(), JsonString(v.variant).c_str(),
                JsonNumber(r.init_s).c_str());
    if (!r.error.empty()) {
      std::printf(", \"error\": %s}", JsonString(r.error).c_str());
      continue;
    }
    std::sort(r.call_us.begin(), r.call_us.end());
    const size_t n = r.call_us.size();
    std::vector<double> sorted_rounds = r.round_us;
    std::sort(sorted_rounds.begin(), sorted_rounds.end());
    const size_t nr = sorted_rounds.size();
    const double median = nr % 2 ? sorted_rounds[nr / 2]
                                 : 0.5 * (sorted_rounds[nr / 2 - 1] + sorted_rounds[nr / 2]);
    const double spread = (sorted_rounds.back() - sorted_rounds.front()) / median;
    std::string round_list;
    for (size_t i = 0; i < r.round_us.size(); ++i)
      round_list += (i ? ", " : "") + JsonNumber(r.round_us[i]);
    std::printf(
        ", \"calls\": %zu, \"eval_us_median\": %s, \"eval_us_min\": %s, \"eval_us_max\": "
        "%s, \"rounds\": %zu, \"round_us\": [%s], \"spread\": %s, "
        "\"checked_vectors\": %d, \"max_rel_diff\": %s",
        n, JsonNumber(median).c_str(), JsonNumber(r.call_us.front()).c_str(),
        JsonNumber(r.call_us.back()).c_str(), nr, round_list.c_str(),
        JsonNumber(spread).c_str(), static_cast<int>(r.checked),
        r.max_rel_diff == HUGE_VAL ? "1e308" : JsonNumber(r.max_rel_diff).c_str());
    if (ref2 >= 0)
      std::printf(", \"max_rel_diff_interpreted\": %s}",
                  r.max_rel_diff_interpreted == HUGE_VAL
                      ? "1e308"
                      : JsonNumber(r.max_rel_diff_interpreted).c_str());
    else
      std::printf("}");
  }
  std::printf("\n]}\n");
  return 0;
}
