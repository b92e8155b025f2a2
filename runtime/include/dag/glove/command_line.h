// The command line of a glove program: options that each take one value
// ("--port PATH"), --help and -h, and the program's messages for mistakes --
// one line "PROGRAM: what is wrong", then the usage, exit status 2.
#ifndef DAG_GLOVE_COMMAND_LINE_H_
#define DAG_GLOVE_COMMAND_LINE_H_

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dag/number.h"

namespace dag {
namespace glove {

class CommandLine {
 public:
  // `usage`: the usage text, whole lines ("usage: PROGRAM ...\n").
  CommandLine(std::string program, std::string usage);

  // `--name VALUE`: take(VALUE) returns false when the value is not one the
  // option takes, and the mistake is "NAME COMPLAINT"; take may also throw
  // std::invalid_argument, whose message is the mistake.
  void Option(const std::string& name, const std::string& complaint,
              std::function<bool(const std::string&)> take);
  // Any text.
  void Text(const std::string& name, std::string* value);
  // One of `choices`, written exactly so; the mistake is "NAME is A, B or C".
  void Choice(const std::string& name, const std::vector<int>& choices,
              int* value);
  // A finite decimal number (dag/number.h) in [lo, hi].
  void Number(const std::string& name, const std::string& complaint, double lo,
              double hi, double* value);
  // A whole number in [lo, hi] (dag::ParseWholeNumber).
  template <typename Int>
  void Whole(const std::string& name, const std::string& complaint,
             long long lo, long long hi, Int* value) {
    Option(name, complaint, [lo, hi, value](const std::string& text) {
      long long n = 0;
      if (!ParseWholeNumber(text, lo, hi, &n)) return false;
      *value = static_cast<Int>(n);
      return true;
    });
  }

  // Reads argv in order. Returns the exit status when the program is to stop
  // now: 0 after --help or -h (the usage on stderr), 2 after a mistake (an
  // option that is not one of these, an option without its value, a value the
  // option does not take: Usage). Otherwise nothing: every option given has
  // been taken.
  std::optional<int> Parse(int argc, const char* const* argv) const;

  // "PROGRAM: message" (when not empty) and the usage on stderr; returns 2.
  int Usage(const std::string& message) const;

 private:
  struct Taker {
    std::string complaint;
    std::function<bool(const std::string&)> take;
  };
  std::string program_;
  std::string usage_;
  std::map<std::string, Taker> options_;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_COMMAND_LINE_H_
