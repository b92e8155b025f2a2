#include "dag/eval_json.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <system_error>

namespace dag {

std::vector<double> ParamsFromSettings(
    const Model& model, const std::vector<std::string>& settings) {
  std::vector<double> q = model.DefaultParams();
  for (const std::string& setting : settings) {
    const size_t eq = setting.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw std::invalid_argument("--set '" + setting +
                                  "': expected name=value");
    }
    const std::string name = setting.substr(0, eq);
    const std::string text = setting.substr(eq + 1);
    const int index = model.FindParam(name);
    if (index < 0) {
      std::string known;
      for (const ParamInfo& p : model.params())
        known += (known.empty() ? "" : ", ") + p.name;
      throw std::invalid_argument(
          "--set '" + setting + "': model '" + model.name() +
          "' has no parameter '" + name +
          "' (parameters: " + (known.empty() ? "none" : known) + ")");
    }
    const char* begin = text.c_str();
    char* end = nullptr;
    const double value = std::strtod(begin, &end);
    if (text.empty() || end != begin + text.size() || !std::isfinite(value)) {
      throw std::invalid_argument("--set '" + setting + "': '" + text +
                                  "' is not a finite number");
    }
    q[index] = value;
  }
  return q;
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
class JsonWriter {
 public:
  void Key(const std::string& key, bool first) {
    out_ += first ? "\n" : ",\n";
    out_ += std::string(depth_, ' ') + JsonString(key) + ": ";
  }
  template <typename Each>
  void List(size_t size, Each&& each) {
    if (size == 0) {
      out_ += "[]";
      return;
    }
    out_ += "[";
    ++depth_;
    for (size_t i = 0; i < size; ++i) {
      out_ += i == 0 ? "\n" : ",\n";
      out_ += std::string(depth_, ' ');
      each(i);
    }
    --depth_;
    out_ += "\n" + std::string(depth_, ' ') + "]";
  }
  void Raw(const std::string& text) { out_ += text; }
  void Open() {
    out_ += "{";
    ++depth_;
  }
  std::string Close() {
    --depth_;
    return out_ + "\n}\n";
  }

 private:
  std::string out_;
  int depth_ = 0;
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
