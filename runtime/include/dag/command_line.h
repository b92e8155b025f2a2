// The command line of every C++ program of the project (spec/cli.md, "One
// convention"): options that take one value ("--port PATH", also
// "--port=PATH") or none (flags), short aliases ("-o"), --help (every option
// described, on standard output) and --version, and the one way mistakes are
// reported:
//   PROGRAM: error: MESSAGE (PROGRAM --help shows the usage)    exit status 2
// for the command line itself (without the parenthesis when the option's
// value reads well but names nothing: "--set widht=2"), and
//   PROGRAM: error: MESSAGE                                      exit status 1
// for anything that fails afterwards (an input that cannot be read, an output
// that cannot be written, a failed run).
#ifndef DAG_COMMAND_LINE_H_
#define DAG_COMMAND_LINE_H_

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dag/number.h"

namespace dag {

// The exit statuses of every program.
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // bad input, an output not written, a failure
constexpr int kExitUsage = 2;    // a mistake on the command line

// The project's version (pyproject.toml), as `dagc --version` prints it.
const char* Version();

class CommandLine {
 public:
  // `usage`: the synopsis after "usage: " (may span lines, each later one
  // indented by the caller); `about`: what the program does, a sentence or
  // two for --help.
  CommandLine(std::string program, std::string usage, std::string about = "");

  // How an option is shown by --help.
  class Entry {
   public:
    // `metavar` names the value ("PATH"; ignored for flags), `text` says what
    // the option does.
    Entry& Help(std::string metavar, std::string text);
    // Another name for the option ("-o" beside "--output").
    Entry& Alias(std::string name);

   private:
    friend class CommandLine;
    CommandLine* owner_ = nullptr;
    std::string name_;
    std::vector<std::string> aliases_;
    std::string metavar_ = "VALUE";
    std::string text_;
    std::string complaint_;
    bool flag_ = false;
    std::function<bool(const std::string&)> take_;
  };

  // `--name VALUE`: take(VALUE) returns false when the value is not one the
  // option takes, and the mistake is "NAME COMPLAINT"; take may also throw
  // std::invalid_argument, whose message is the mistake. Given again, take is
  // called again (repeatable options append, others keep the last).
  Entry& Option(const std::string& name, const std::string& complaint,
                std::function<bool(const std::string&)> take);
  // `--name`, no value: *value becomes true.
  Entry& Flag(const std::string& name, bool* value);
  // Any text but the empty one.
  Entry& Text(const std::string& name, std::string* value);
  // One of `choices`, written exactly so; the mistake is "NAME is A, B or C".
  Entry& Choice(const std::string& name, const std::vector<int>& choices,
                int* value);
  // A finite decimal number (dag/number.h) in [lo, hi].
  Entry& Number(const std::string& name, const std::string& complaint,
                double lo, double hi, double* value);
  // A whole number in [lo, hi] (dag::ParseWholeNumber).
  template <typename Int>
  Entry& Whole(const std::string& name, const std::string& complaint,
               long long lo, long long hi, Int* value) {
    return Option(name, complaint, [lo, hi, value](const std::string& text) {
      long long n = 0;
      if (!ParseWholeNumber(text, lo, hi, &n)) return false;
      *value = static_cast<Int>(n);
      return true;
    });
  }

  // Reads argv in order. Returns the exit status when the program is to stop
  // now: 0 after --help or -h (HelpText() on standard output) or --version,
  // 2 after a mistake (an option that is not one of these, an option without
  // its value, a value the option does not take: Usage). Otherwise nothing:
  // every option given has been taken.
  std::optional<int> Parse(int argc, const char* const* argv);

  // "PROGRAM: error: MESSAGE (PROGRAM --help shows the usage)" on standard
  // error; returns kExitUsage.
  int Usage(const std::string& message) const;
  // "PROGRAM: error: MESSAGE" on standard error; returns kExitUsage: a value
  // that reads well but names nothing (a parameter, a model or a lod the model
  // has not: the messages of dag::UsageError, the same as dagc's).
  int Refuse(const std::string& message) const;
  // "PROGRAM: error: MESSAGE" on standard error; returns kExitFailure.
  int Fail(const std::string& message) const;
  // The usage line, `about` and every option with its help.
  std::string HelpText() const;
  const std::string& program() const { return program_; }

 private:
  Entry& Add(const std::string& name);

  std::string program_;
  std::string usage_;
  std::string about_;
  std::vector<std::string> order_;              // names, as registered
  std::map<std::string, Entry> entries_;        // by name
  std::map<std::string, std::string> aliases_;  // alias -> name
};

// "WxH", each a whole number in [lo, hi] ("640x480").
bool ParseSize(const std::string& text, int lo, int hi, int* width,
               int* height);

// "" when the outputs of one run (option, path; a path "" is not given; "-"
// is standard output) are different files, else the mistake: "--output and
// --truth are one file, same.avi" (also through a symlink or another
// spelling of the path).
std::string SameOutputs(
    const std::vector<std::pair<std::string, std::string>>& option_and_path);

}  // namespace dag

#endif  // DAG_COMMAND_LINE_H_
