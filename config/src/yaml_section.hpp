#pragma once
// Reading one map of a YAML file for the loaders of config/: every key required, every number
// within its range, every mistake recorded with its dotted key, so that a load reports them all.

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <set>
#include <string>
#include <vector>

namespace balancer::yaml_section {

/// The mistakes of one load, each "SOURCE: KEY: WHAT".
class Problems {
 public:
  explicit Problems(std::string source) : source_(std::move(source)) {}
  void add(const std::string& key, const std::string& what);
  [[nodiscard]] bool none() const noexcept { return messages_.empty(); }
  [[nodiscard]] const std::string& source() const noexcept { return source_; }
  /// Throws ConfigError with every message, if there is one.
  void throw_if_any() const;

 private:
  std::string source_;
  std::vector<std::string> messages_;
};

/// A map of the file that remembers which keys were read, so that unknown ones are reported.
/// A read that fails records its problem and returns a value within range, so that the load
/// goes on and finds the next mistake. A missing or malformed map is one problem, not one per key.
class Section {
 public:
  Section(const YAML::Node& node, std::string path, Problems& problems);

  double number(const std::string& key, double min, double max);
  long integer(const std::string& key, long min, long max);
  int sign(const std::string& key);  ///< 1 or -1
  bool boolean(const std::string& key);
  /// A scalar of at most max_length characters.
  std::string text(const std::string& key, std::size_t max_length);
  /// One of `choices`; returns the first if it is not.
  std::string choice(const std::string& key, std::initializer_list<const char*> choices);
  Section section(const std::string& key);

  /// Every key of the map must have been read.
  void finish() const;
  void fail_key(const std::string& key, const std::string& what) const;

 private:
  /// The value, or an undefined node after recording why there is none.
  YAML::Node get(const std::string& key);
  [[nodiscard]] std::string name(const std::string& key) const;

  YAML::Node node_;
  std::string path_;
  Problems& problems_;
  bool usable_ = true;
  std::set<std::string> used_;
};

/// Set-up: a file's YAML, or a message naming the file.
[[nodiscard]] YAML::Node load_yaml(const std::string& path, const std::string& what);
[[nodiscard]] YAML::Node parse_yaml(const std::string& text, const std::string& source);

}  // namespace balancer::yaml_section
