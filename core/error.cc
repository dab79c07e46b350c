#include "core/error.h"

#include <sstream>

namespace s2m::core {

namespace {
std::string format(const std::string& file, int line, const std::string& message) {
  std::ostringstream out;
  out << file;
  if (line > 0) out << ':' << line;
  if (!file.empty() || line > 0) out << ": ";
  out << message;
  return out.str();
}
}  // namespace

InputError::InputError(std::string file, int line, std::string message)
    : std::runtime_error(format(file, line, message)),
      file_(std::move(file)),
      line_(line),
      message_(std::move(message)) {}

}  // namespace s2m::core
