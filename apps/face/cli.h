// What the face programs' command lines read beyond dag/command_line.h.
#ifndef DAG_APPS_FACE_CLI_H_
#define DAG_APPS_FACE_CLI_H_

#include <string>
#include <utility>

namespace dag::face {

// "A:B", whole numbers 0 <= A < B (a range of frames).
bool ParseRange(const std::string& text, std::pair<int, int>* range);

}  // namespace dag::face

#endif  // DAG_APPS_FACE_CLI_H_
