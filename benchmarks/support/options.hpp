// Command-line values for the benchmarks: a number that must parse completely (the option named in
// the error), and the value that follows an option.
#pragma once

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

namespace racetick::bench {

/// `program: OPTION expects an integer, got 'VALUE'` unless all of `value` is an integer.
inline int parse_int(const std::string& program, const std::string& option, const std::string& value) {
  try {
    std::size_t used = 0;
    const int v = std::stoi(value, &used);
    if (used == value.size()) return v;
  } catch (const std::exception&) {
  }
  throw std::runtime_error(program + ": " + option + " expects an integer, got '" + value + "'");
}

/// `program: OPTION expects a number, got 'VALUE'` unless all of `value` is a finite number.
inline double parse_double(const std::string& program, const std::string& option, const std::string& value) {
  try {
    std::size_t used = 0;
    const double v = std::stod(value, &used);
    if (used == value.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw std::runtime_error(program + ": " + option + " expects a number, got '" + value + "'");
}

/// Walks argv: `next()` is the value after the current option (throws `program: OPTION needs a value`).
class Args {
 public:
  Args(std::string program, int argc, char** argv) : program_(std::move(program)), argc_(argc), argv_(argv) {}
  /// The next option, false at the end.
  bool advance() { return ++i_ < argc_; }
  [[nodiscard]] std::string option() const { return argv_[i_]; }
  std::string next() {
    if (i_ + 1 >= argc_) throw std::runtime_error(program_ + ": " + option() + " needs a value");
    return argv_[++i_];
  }
  int next_int() {
    const std::string o = option();
    return parse_int(program_, o, next());
  }
  double next_double() {
    const std::string o = option();
    return parse_double(program_, o, next());
  }

 private:
  std::string program_;
  int argc_;
  char** argv_;
  int i_ = 0;
};

}  // namespace racetick::bench
