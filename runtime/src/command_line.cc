#include "dag/command_line.h"

#include <sys/stat.h>

#include <climits>
#include <cstdlib>
#include <iostream>
#include <stdexcept>

#ifndef DAG_VERSION
#define DAG_VERSION "unknown"
#endif

namespace dag {

const char* Version() { return DAG_VERSION; }

CommandLine::CommandLine(std::string program, std::string usage,
                         std::string about)
    : program_(std::move(program)),
      usage_(std::move(usage)),
      about_(std::move(about)) {}

CommandLine::Entry& CommandLine::Entry::Help(std::string metavar,
                                             std::string text) {
  if (!metavar.empty()) metavar_ = std::move(metavar);
  text_ = std::move(text);
  return *this;
}

CommandLine::Entry& CommandLine::Entry::Alias(std::string name) {
  owner_->aliases_[name] = name_;
  aliases_.push_back(std::move(name));
  return *this;
}

CommandLine::Entry& CommandLine::Add(const std::string& name) {
  if (entries_.count(name) == 0) order_.push_back(name);
  Entry& e = entries_[name];
  e.owner_ = this;
  e.name_ = name;
  return e;
}

CommandLine::Entry& CommandLine::Option(
    const std::string& name, const std::string& complaint,
    std::function<bool(const std::string&)> take) {
  Entry& e = Add(name);
  e.complaint_ = complaint;
  e.take_ = std::move(take);
  return e;
}

CommandLine::Entry& CommandLine::Flag(const std::string& name, bool* value) {
  Entry& e = Option(name, "", [value](const std::string&) {
    *value = true;
    return true;
  });
  e.flag_ = true;
  return e;
}

CommandLine::Entry& CommandLine::Text(const std::string& name,
                                      std::string* value) {
  return Option(name, "wants a value, not an empty one",
                [value](const std::string& text) {
                  if (text.empty()) return false;
                  *value = text;
                  return true;
                });
}

CommandLine::Entry& CommandLine::Choice(const std::string& name,
                                        const std::vector<int>& choices,
                                        int* value) {
  std::string complaint = "is";
  for (size_t i = 0; i < choices.size(); ++i) {
    complaint += i == 0 ? " " : i + 1 == choices.size() ? " or " : ", ";
    complaint += std::to_string(choices[i]);
  }
  Entry& e = Option(name, complaint, [choices, value](const std::string& text) {
    for (int c : choices) {
      if (text == std::to_string(c)) {
        *value = c;
        return true;
      }
    }
    return false;
  });
  std::string metavar;
  for (int c : choices)
    metavar += (metavar.empty() ? "" : "|") + std::to_string(c);
  e.metavar_ = metavar;
  return e;
}

CommandLine::Entry& CommandLine::Number(const std::string& name,
                                        const std::string& complaint, double lo,
                                        double hi, double* value) {
  return Option(name, complaint, [lo, hi, value](const std::string& text) {
    double x = 0.0;
    if (!ParseFiniteNumber(text, &x) || x < lo || x > hi) return false;
    *value = x;
    return true;
  });
}

std::optional<int> CommandLine::Parse(int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << HelpText() << std::flush;
      return kExitOk;
    }
    if (arg == "--version") {
      std::cout << program_ << " " << Version() << "\n" << std::flush;
      return kExitOk;
    }
    std::optional<std::string> inline_value;  // --name=VALUE
    const size_t equals = arg.find('=');
    if (arg.rfind("--", 0) == 0 && equals != std::string::npos) {
      inline_value = arg.substr(equals + 1);
      arg = arg.substr(0, equals);
    }
    const auto alias = aliases_.find(arg);
    const std::string name = alias == aliases_.end() ? arg : alias->second;
    const auto entry = entries_.find(name);
    if (entry == entries_.end()) {
      return Usage(arg.size() > 1 && arg[0] == '-'
                       ? "unknown option '" + arg + "'"
                       : "unexpected argument '" + arg + "'");
    }
    const Entry& e = entry->second;
    std::string value;
    if (e.flag_) {
      if (inline_value) return Usage(arg + " takes no value");
    } else if (inline_value) {
      value = *inline_value;
    } else if (i + 1 < argc) {
      value = argv[++i];
    } else {
      return Usage(arg + " needs a value");
    }
    try {
      if (!e.take_(value)) return Usage(arg + " " + e.complaint_);
    } catch (const std::invalid_argument& error) {
      return Usage(error.what());
    }
  }
  return std::nullopt;
}

int CommandLine::Usage(const std::string& message) const {
  std::cerr << program_ << ": error: " << message << " (" << program_
            << " --help shows the usage)" << std::endl;
  return kExitUsage;
}

int CommandLine::Refuse(const std::string& message) const {
  std::cerr << program_ << ": error: " << message << std::endl;
  return kExitUsage;
}

int CommandLine::Fail(const std::string& message) const {
  std::cerr << program_ << ": error: " << message << std::endl;
  return kExitFailure;
}

std::string CommandLine::HelpText() const {
  std::string out = "usage: " + usage_;
  if (out.back() != '\n') out += "\n";
  if (!about_.empty())
    out += "\n" + about_ + (about_.back() == '\n' ? "" : "\n");
  out += "\noptions:\n";
  auto line = [&out](std::string names, const std::string& text) {
    names = "  " + names;
    if (names.size() > 26) {
      out += names + "\n" + std::string(28, ' ') + text + "\n";
    } else {
      out += names + std::string(28 - names.size(), ' ') + text + "\n";
    }
  };
  for (const std::string& name : order_) {
    const Entry& e = entries_.at(name);
    std::string names;
    for (const std::string& a : e.aliases_) names += a + ", ";
    names += name;
    if (!e.flag_) names += " " + e.metavar_;
    line(names, e.text_);
  }
  line("-h, --help", "print this help and exit");
  line("--version", "print the version and exit");
  return out;
}

bool ParseSize(const std::string& text, int lo, int hi, int* width,
               int* height) {
  const size_t x = text.find('x');
  long long w = 0, h = 0;
  if (x == std::string::npos ||
      !ParseWholeNumber(text.substr(0, x), lo, hi, &w) ||
      !ParseWholeNumber(text.substr(x + 1), lo, hi, &h)) {
    return false;
  }
  *width = static_cast<int>(w);
  *height = static_cast<int>(h);
  return true;
}

namespace {

// One spelling of the file `path` names: its device and inode if it exists,
// else the real path of its directory and its name.
std::string Identity(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) == 0) {
    return "inode " + std::to_string(st.st_dev) + ":" +
           std::to_string(st.st_ino);
  }
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "."
                          : slash == 0               ? "/"
                                                     : path.substr(0, slash);
  const std::string name =
      slash == std::string::npos ? path : path.substr(slash + 1);
  char real[PATH_MAX];
  if (realpath(dir.c_str(), real) == nullptr) return "path " + path;
  return "path " + std::string(real) + "/" + name;
}

}  // namespace

std::string SameOutputs(
    const std::vector<std::pair<std::string, std::string>>& option_and_path) {
  for (size_t i = 0; i < option_and_path.size(); ++i) {
    const auto& [a, pa] = option_and_path[i];
    if (pa.empty()) continue;
    for (size_t j = i + 1; j < option_and_path.size(); ++j) {
      const auto& [b, pb] = option_and_path[j];
      if (pb.empty()) continue;
      const bool same =
          pa == "-" || pb == "-" ? pa == pb : Identity(pa) == Identity(pb);
      // A device (/dev/null) takes any number of writers.
      struct stat st;
      const bool device = stat(pa.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
      if (same && !device) {
        return a + " and " + b + " are one file, " + pb;
      }
    }
  }
  return "";
}

}  // namespace dag
