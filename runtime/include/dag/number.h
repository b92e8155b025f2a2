// Numbers on command lines: the one reading of a decimal number that every
// program of the project (`--set`, dag-render's angles, the glove programs'
// rates and counts, the face programs' limits) uses, so that they all refuse
// the same texts.
#ifndef DAG_NUMBER_H_
#define DAG_NUMBER_H_

#include <string_view>

namespace dag {

// What a text is as a number.
enum class NumberText {
  kFinite,     // a finite decimal number: *value holds it
  kNonFinite,  // nan, inf, infinity (any case, signed), or a decimal number
               // beyond the range of a double
  kNotANumber  // anything else
};

// A decimal number: [+-] digits [. [digits]] [(e|E) [+-] digits], or
// [+-] . digits [(e|E) [+-] digits] -- the language of spec/cli.md#--set
// (dagc/settings.py's _NUMBER). Nothing else: no spaces before or after, no hex
// (0x10), no digit separators, no words. *value is set only for kFinite.
NumberText ReadNumber(std::string_view text, double* value);

// ReadNumber(text, value) == NumberText::kFinite.
bool ParseFiniteNumber(std::string_view text, double* value);

// A finite decimal number that is a whole number within [lo, hi] ("200",
// "2e2"; not "2.5").
bool ParseWholeNumber(std::string_view text, long long lo, long long hi,
                      long long* value);

}  // namespace dag

#endif  // DAG_NUMBER_H_
