#pragma once
// One exception type for every user-facing failure. The message names the file, frame or field
// at fault, so the CLI can print it as one line and exit non-zero.

#include <sstream>
#include <stdexcept>
#include <string>

namespace wingbeat {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Builds a message from streamable parts: throw MakeError("file ", path, ": ", what).
template <typename... Parts>
Error MakeError(const Parts&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return Error(out.str());
}

}  // namespace wingbeat
