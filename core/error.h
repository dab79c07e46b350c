#pragma once
// The one error type for bad input: a file, a line (0 when the problem is not
// tied to a line) and what is wrong. what() reads "file:line: message".

#include <stdexcept>
#include <string>

namespace s2m::core {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string message);
  InputError(std::string file, std::string message) : InputError(std::move(file), 0, std::move(message)) {}

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  int line_;
  std::string message_;
};

// A command line that is wrong whatever the files hold (a flag's value out of its format,
// flags that cannot go together): `sketch2mocap` exits 2 for it, as for CLI11's own
// errors, where other bad input exits 1.
class UsageError : public InputError {
 public:
  using InputError::InputError;
};

}  // namespace s2m::core
