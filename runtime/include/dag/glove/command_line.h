// The glove programs read their command lines as every program of the project
// does (dag/command_line.h), and check a serial port before they wait on it.
#ifndef DAG_GLOVE_COMMAND_LINE_H_
#define DAG_GLOVE_COMMAND_LINE_H_

#include <string>

#include "dag/command_line.h"

namespace dag {
namespace glove {

using CommandLine = dag::CommandLine;

// "" when `path` can be a glove's serial port (a terminal device that can be
// opened for reading and writing), else what is wrong with it, in a few words
// after "--port PATH: " -- "no such file", "a regular file, not a serial
// port", "not a terminal (Inappropriate ioctl for device)". Programs check it
// at once, before they retry a port that comes and goes.
std::string SerialPortProblem(const std::string& path);

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_COMMAND_LINE_H_
