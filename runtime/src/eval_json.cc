#include "dag/eval_json.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "dag/number.h"
#include "dag/registry.h"

namespace dag {

namespace internal {

int EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::vector<int>> d(a.size() + 1, std::vector<int>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = static_cast<int>(i);
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    for (size_t j = 1; j <= b.size(); ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1,
                          d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[a.size()][b.size()];
}

std::string Closest(std::string_view name,
                    const std::vector<std::string>& candidates) {
  std::string best;
  int best_distance = std::max<int>(1, static_cast<int>(name.size()) / 3) + 1;
  for (const std::string& c : candidates) {
    const int d = EditDistance(name, c);
    if (d < best_distance) {
      best = c;
      best_distance = d;
    }
  }
  return best;
}

}  // namespace internal

namespace {

// "rot[2]" -> base "rot"; false for a name that is not an array element.
bool SplitElement(const std::string& name, std::string* base) {
  if (name.size() < 4 || name.back() != ']') return false;
  const size_t open = name.rfind('[');
  if (open == std::string::npos || open == 0 || open + 2 >= name.size()) {
    return false;
  }
  for (size_t i = open + 1; i + 1 < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return false;
  }
  *base = name.substr(0, open);
  return true;
}

std::string Trim(const std::string& s) {
  const size_t begin = s.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  const size_t end = s.find_last_not_of(" \t");
  return s.substr(begin, end - begin + 1);
}

// The shortest text that reads back as x, without a trailing ".0" (dagc's
// settings._exact).
std::string Exact(double x) {
  std::string s = FormatDouble(x);
  if (s.size() > 2 && s.compare(s.size() - 2, 2, ".0") == 0) s.resize(s.size() - 2);
  return s;
}

double ParseValue(const std::string& setting, const std::string& text) {
  double value = 0.0;
  switch (ReadNumber(text, &value)) {
    case NumberText::kFinite:
      return value;
    case NumberText::kNonFinite:
      throw UsageError("--set " + setting + ": '" + text +
                       "' is not a finite number");
    case NumberText::kNotANumber:
      break;
  }
  throw UsageError("--set " + setting + ": '" + text + "' is not a number");
}

UsageError Unknown(const std::string& setting, const std::string& name,
                     const std::vector<std::string>& names) {
  const std::string no =
      "--set " + setting + ": the model has no parameter '" + name + "'";
  std::string base;
  if (SplitElement(name, &base)) {
    std::vector<std::string> elements;
    for (const std::string& n : names) {
      std::string b;
      if (SplitElement(n, &b) && b == base) elements.push_back(n);
    }
    if (!elements.empty()) {
      return UsageError(no + " ('" + base + "' has " +
                          std::to_string(elements.size()) + " elements: " +
                          elements.front() + " .. " + elements.back() + ")");
    }
  }
  // Arrays folded: rot[0] rot[1] -> rot[2].
  std::vector<std::string> folded;
  std::vector<int> counts;
  std::vector<std::string> candidates = names;
  for (const std::string& n : names) {
    std::string b;
    const bool element = SplitElement(n, &b);
    const std::string key = element ? b : n;
    size_t k = 0;
    while (k < folded.size() && folded[k] != key) ++k;
    if (k == folded.size()) {
      folded.push_back(key);
      counts.push_back(element ? 0 : -1);
      if (element) candidates.push_back(b);
    }
    if (element) ++counts[k];
  }
  const std::string near = internal::Closest(name, candidates);
  if (!near.empty()) return UsageError(no + "; did you mean '" + near + "'?");
  std::string shown;
  for (size_t k = 0; k < folded.size() && k < 12; ++k) {
    if (k > 0) shown += ", ";
    shown += folded[k];
    if (counts[k] >= 0) shown += "[" + std::to_string(counts[k]) + "]";
  }
  if (folded.size() > 12) {
    shown += ", and " + std::to_string(folded.size() - 12) + " more";
  }
  return UsageError(no + " (its parameters: " +
                      (shown.empty() ? "none" : shown) + ")");
}

}  // namespace

std::vector<double> ParamsFromSettings(
    const Model& model, const std::vector<std::string>& settings) {
  std::vector<double> q = model.DefaultParams();
  std::vector<std::string> names;
  for (const ParamInfo& p : model.params()) names.push_back(p.name);
  for (const std::string& setting : settings) {
    const size_t eq = setting.find('=');
    if (eq == std::string::npos || Trim(setting.substr(0, eq)).empty()) {
      throw UsageError("--set " + setting + ": expected NAME=VALUE");
    }
    const std::string name = Trim(setting.substr(0, eq));
    const std::string text = Trim(setting.substr(eq + 1));
    std::vector<int> targets;
    const int index = model.FindParam(name);
    if (index >= 0) {
      targets.push_back(index);
    } else {
      for (size_t i = 0; i < names.size(); ++i) {
        std::string base;
        if (SplitElement(names[i], &base) && base == name) {
          targets.push_back(static_cast<int>(i));
        }
      }
      if (targets.empty()) throw Unknown(setting, name, names);
    }
    const double value = ParseValue(setting, text);
    for (int i : targets) {
      const ParamInfo& p = model.param(i);
      if (p.has_lower() && !(p.lower <= value && value <= p.upper)) {
        // The value as the user wrote it, the bounds to every digit (as
        // dagc's): a value just past a bound must not read as the bound.
        throw UsageError("--set " + setting + ": " + text +
                           " is outside the bounds [" + Exact(p.lower) + ", " +
                           Exact(p.upper) + "] of '" + p.name + "'");
      }
      q[i] = value;
    }
  }
  return q;
}

std::unique_ptr<Model> ModelFromOption(const std::string& name_or_path) {
  const std::string suffix = ".json";
  const bool is_file =
      name_or_path.size() >= suffix.size() &&
      name_or_path.compare(name_or_path.size() - suffix.size(), suffix.size(),
                           suffix) == 0;
  const ModelRegistry& registry = ModelRegistry::Global();
  if (!is_file && !registry.Contains(name_or_path)) {
    const std::vector<std::string> names = registry.Names();
    const std::string no = "--model " + name_or_path + ": no model '" +
                           name_or_path + "' is compiled in";
    const std::string near = internal::Closest(name_or_path, names);
    if (!near.empty()) {
      throw UsageError(no + "; did you mean '" + near + "'?");
    }
    std::string known;
    for (const std::string& n : names) {
      known += (known.empty() ? "" : ", ") + n;
    }
    const std::string which =
        known.empty() ? "none is" : "compiled in: " + known;
    throw UsageError(no + " (" + which + "; an IR file ends in .json)");
  }
  return LoadModel(name_or_path);
}

int LodFromOption(const Model& model, const std::string& name) {
  const int lod = model.FindLod(name);
  if (lod >= 0) return lod;
  std::vector<std::string> names;
  for (const Lod& l : model.lods()) names.push_back(l.name);
  const std::string no = "--lod " + name + ": the model has no lod '" + name + "'";
  const std::string near = internal::Closest(name, names);
  if (!near.empty()) throw UsageError(no + "; did you mean '" + near + "'?");
  std::string known;
  for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
  throw UsageError(no + (known.empty() ? " (it has none)"
                                       : " (its lods: " + known + ")"));
}

std::string FormatDouble(double x) {
  if (std::isnan(x)) return "NaN";
  if (std::isinf(x)) return x > 0 ? "Infinity" : "-Infinity";
  // Shortest round-trip digits in scientific form, then laid out as Python's
  // repr: positional for exponents -4 .. 15, scientific otherwise.
  char buf[64];
  const auto result =
      std::to_chars(buf, buf + sizeof(buf), x, std::chars_format::scientific);
  std::string sci(buf, result.ptr);
  const size_t e = sci.find('e');
  std::string mantissa = sci.substr(0, e);
  const int exponent = std::atoi(sci.c_str() + e + 1);
  std::string sign;
  if (mantissa[0] == '-') {
    sign = "-";
    mantissa.erase(0, 1);
  }
  std::string digits;
  for (char c : mantissa) {
    if (c != '.') digits += c;
  }
  if (exponent < -4 || exponent >= 16) {
    std::string out = sign + digits.substr(0, 1);
    if (digits.size() > 1) out += "." + digits.substr(1);
    char exp_buf[16];
    std::snprintf(exp_buf, sizeof(exp_buf), "e%c%02d", exponent < 0 ? '-' : '+',
                  std::abs(exponent));
    return out + exp_buf;
  }
  const int point = exponent + 1;  // digits before the decimal point
  std::string out;
  if (point <= 0) {
    out = "0." + std::string(-point, '0') + digits;
  } else if (point >= static_cast<int>(digits.size())) {
    out = digits + std::string(point - digits.size(), '0') + ".0";
  } else {
    out = digits.substr(0, point) + "." + digits.substr(point);
  }
  return sign + out;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  char buf[16];
  for (size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      ++i;
      switch (c) {
        case '"':
          out += "\\\"";
          break;
        case '\\':
          out += "\\\\";
          break;
        case '\n':
          out += "\\n";
          break;
        case '\r':
          out += "\\r";
          break;
        case '\t':
          out += "\\t";
          break;
        case '\b':
          out += "\\b";
          break;
        case '\f':
          out += "\\f";
          break;
        default:
          if (c < 0x20) {
            std::snprintf(buf, sizeof(buf), "\\u%04x", c);
            out += buf;
          } else {
            out += static_cast<char>(c);
          }
      }
      continue;
    }
    // UTF-8 sequence -> code point -> \uXXXX (surrogate pairs above U+FFFF).
    int length = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 1;
    unsigned code = length == 4 ? c & 0x07 : length == 3 ? c & 0x0F : c & 0x1F;
    if (length == 1 || i + length > s.size()) {
      code = 0xFFFD;  // not UTF-8: the replacement character
      length = 1;
    } else {
      for (int k = 1; k < length; ++k) code = (code << 6) | (s[i + k] & 0x3F);
    }
    i += length;
    if (code >= 0x10000) {
      code -= 0x10000;
      std::snprintf(buf, sizeof(buf), "\\u%04x\\u%04x", 0xD800 + (code >> 10),
                    0xDC00 + (code & 0x3FF));
    } else {
      std::snprintf(buf, sizeof(buf), "\\u%04x", code);
    }
    out += buf;
  }
  return out + "\"";
}

namespace {

// json.dumps(indent=1) layout: one element per line, one space per level.
// Python's json.dumps(obj) without indent: one line, ", " and ": " between
// items (the JSON of `dagc eval`, compact: spec/cli.md).
class JsonWriter {
 public:
  void Key(const std::string& key, bool first) {
    if (!first) out_ += ", ";
    out_ += JsonString(key) + ": ";
  }
  template <typename Each>
  void List(size_t size, Each&& each) {
    out_ += "[";
    for (size_t i = 0; i < size; ++i) {
      if (i > 0) out_ += ", ";
      each(i);
    }
    out_ += "]";
  }
  void Raw(const std::string& text) { out_ += text; }
  void Open() { out_ += "{"; }
  std::string Close() { return out_ + "}\n"; }

 private:
  std::string out_;
};

}  // namespace

std::string EvalJson(const Model& model, const std::vector<double>& q, int lod,
                     bool* all_finite) {
  if (static_cast<int>(q.size()) != model.num_params()) {
    throw std::invalid_argument(
        "EvalJson: model '" + model.name() + "' takes " +
        std::to_string(model.num_params()) + " parameters");
  }
  std::vector<int> nodes;
  if (lod >= 0) {
    nodes = model.lods().at(lod).nodes;
  } else {
    for (int i = 0; i < model.num_nodes(); ++i) nodes.push_back(i);
  }
  const size_t P = static_cast<size_t>(model.num_params());
  std::vector<double> positions(3 * nodes.size());
  std::vector<double> jacobian(3 * nodes.size() * P);
  if (lod >= 0) {
    model.EvaluateLod(lod, q.data(), positions.data(), jacobian.data());
  } else {
    model.Evaluate(q.data(), positions.data(), jacobian.data());
  }
  if (all_finite != nullptr) {
    *all_finite =
        AllFinite(positions.data(), static_cast<int>(positions.size())) &&
        AllFinite(jacobian.data(), static_cast<int>(jacobian.size()));
  }

  JsonWriter w;
  w.Open();
  w.Key("model", true);
  w.Raw(JsonString(model.name()));
  w.Key("params", false);
  w.List(P, [&](size_t i) {
    w.Raw(JsonString(model.param(static_cast<int>(i)).name));
  });
  w.Key("q", false);
  w.List(P, [&](size_t i) { w.Raw(FormatDouble(q[i])); });
  w.Key("nodes", false);
  w.List(nodes.size(),
         [&](size_t k) { w.Raw(JsonString(model.node_names()[nodes[k]])); });
  w.Key("positions", false);
  w.List(nodes.size(), [&](size_t k) {
    w.List(3, [&](size_t a) { w.Raw(FormatDouble(positions[3 * k + a])); });
  });
  w.Key("jacobian", false);
  w.List(3 * nodes.size(), [&](size_t r) {
    w.List(P, [&](size_t j) { w.Raw(FormatDouble(jacobian[r * P + j])); });
  });
  return w.Close();
}

}  // namespace dag
