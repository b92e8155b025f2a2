#include "dag/glove/command_line.h"

#include <iostream>
#include <stdexcept>
#include <utility>

namespace dag {
namespace glove {

CommandLine::CommandLine(std::string program, std::string usage)
    : program_(std::move(program)), usage_(std::move(usage)) {}

void CommandLine::Option(const std::string& name, const std::string& complaint,
                         std::function<bool(const std::string&)> take) {
  options_[name] = Taker{complaint, std::move(take)};
}

void CommandLine::Text(const std::string& name, std::string* value) {
  Option(name, "", [value](const std::string& text) {
    *value = text;
    return true;
  });
}

void CommandLine::Choice(const std::string& name,
                         const std::vector<int>& choices, int* value) {
  std::string complaint = "is";
  for (size_t i = 0; i < choices.size(); ++i) {
    complaint += i == 0 ? " " : i + 1 == choices.size() ? " or " : ", ";
    complaint += std::to_string(choices[i]);
  }
  Option(name, complaint, [choices, value](const std::string& text) {
    for (int c : choices) {
      if (text == std::to_string(c)) {
        *value = c;
        return true;
      }
    }
    return false;
  });
}

void CommandLine::Number(const std::string& name, const std::string& complaint,
                         double lo, double hi, double* value) {
  Option(name, complaint, [lo, hi, value](const std::string& text) {
    double x = 0.0;
    if (!ParseFiniteNumber(text, &x) || x < lo || x > hi) return false;
    *value = x;
    return true;
  });
}

std::optional<int> CommandLine::Parse(int argc, const char* const* argv) const {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      Usage("");
      return 0;
    }
    const auto option = options_.find(arg);
    if (option == options_.end() || i + 1 >= argc) {
      return Usage("unexpected argument '" + arg + "'");
    }
    const std::string value = argv[++i];
    try {
      if (!option->second.take(value)) {
        return Usage(arg + " " + option->second.complaint);
      }
    } catch (const std::invalid_argument& e) {
      return Usage(e.what());
    }
  }
  return std::nullopt;
}

int CommandLine::Usage(const std::string& message) const {
  if (!message.empty()) std::cerr << program_ << ": " << message << "\n";
  std::cerr << usage_;
  return 2;
}

}  // namespace glove
}  // namespace dag
