#pragma once
// An environment variable set for a test and given back as it was (or unset) at its end, also
// when an assertion ends the test early.
#include <cstdlib>
#include <optional>
#include <string>

namespace balancer::test {

class EnvironmentVariable {
 public:
  explicit EnvironmentVariable(std::string name) : name_(std::move(name)) {
    if (const char* v = std::getenv(name_.c_str())) was_ = v;
  }
  ~EnvironmentVariable() {
    if (was_) {
      ::setenv(name_.c_str(), was_->c_str(), 1);
    } else {
      ::unsetenv(name_.c_str());
    }
  }
  EnvironmentVariable(const EnvironmentVariable&) = delete;
  EnvironmentVariable& operator=(const EnvironmentVariable&) = delete;
  void set(const std::string& value) const { ::setenv(name_.c_str(), value.c_str(), 1); }
  void unset() const { ::unsetenv(name_.c_str()); }

 private:
  std::string name_;
  std::optional<std::string> was_;
};

}  // namespace balancer::test
