#include "yaml_section.hpp"

#include <cmath>
#include <cstdio>

#include "balancer/config/config.hpp"

namespace balancer::yaml_section {
namespace {

std::string shown(const YAML::Node& v) {
  if (v.IsMap()) return "a map";
  if (v.IsSequence()) return "a list";
  return "'" + v.Scalar() + "'";
}

std::string number_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

}  // namespace

void Problems::add(const std::string& key, const std::string& what) {
  messages_.push_back(source_ + ": " + (key.empty() ? "" : key + ": ") + what);
}

void Problems::throw_if_any() const {
  if (!messages_.empty()) throw ConfigError(messages_);
}

Section::Section(const YAML::Node& node, std::string path, Problems& problems)
    : node_(node), path_(std::move(path)), problems_(problems) {
  if (!node_.IsDefined()) {
    usable_ = false;  // its absence is already recorded
  } else if (!node_.IsMap()) {
    usable_ = false;
    problems_.add(path_, path_.empty() ? "the file must be a YAML map" : "must be a map");
  }
}

YAML::Node Section::get(const std::string& key) {
  if (!usable_) return YAML::Node(YAML::NodeType::Undefined);
  used_.insert(key);
  YAML::Node v = node_[key];
  if (!v.IsDefined() || v.IsNull()) {
    fail_key(key, "missing");
    return YAML::Node(YAML::NodeType::Undefined);
  }
  return v;
}

double Section::number(const std::string& key, double min, double max) {
  const YAML::Node v = get(key);
  if (!v.IsDefined()) return min;
  double x = min;
  if (!v.IsScalar() || !YAML::convert<double>::decode(v, x)) {
    fail_key(key, "must be a number, got " + shown(v));
    return min;
  }
  if (!std::isfinite(x)) {
    fail_key(key, "must be a finite number, got " + shown(v));
    return min;
  }
  if (x < min || x > max) {
    fail_key(key, "must be within " + number_text(min) + ".." + number_text(max) + ", got " +
                      number_text(x));
    return min;
  }
  return x;
}

long Section::integer(const std::string& key, long min, long max) {
  const YAML::Node v = get(key);
  if (!v.IsDefined()) return min;
  long x = min;
  if (!v.IsScalar() || !YAML::convert<long>::decode(v, x)) {
    fail_key(key, "must be an integer, got " + shown(v));
    return min;
  }
  if (x < min || x > max) {
    fail_key(key, "must be within " + std::to_string(min) + ".." + std::to_string(max) + ", got " +
                      std::to_string(x));
    return min;
  }
  return x;
}

int Section::sign(const std::string& key) {
  const YAML::Node v = get(key);
  if (!v.IsDefined()) return 1;
  long x = 0;
  if (!v.IsScalar() || !YAML::convert<long>::decode(v, x) || (x != 1 && x != -1)) {
    fail_key(key, "must be 1 or -1, got " + shown(v));
    return 1;
  }
  return static_cast<int>(x);
}

bool Section::boolean(const std::string& key) {
  const YAML::Node v = get(key);
  if (!v.IsDefined()) return false;
  if (!v.IsScalar() || (v.Scalar() != "true" && v.Scalar() != "false")) {
    fail_key(key, "must be true or false, got " + shown(v));
    return false;
  }
  return v.Scalar() == "true";
}

std::string Section::text(const std::string& key, std::size_t max_length) {
  const YAML::Node v = get(key);
  if (!v.IsDefined()) return {};
  if (!v.IsScalar()) {
    fail_key(key, "must be text, got " + shown(v));
    return {};
  }
  if (v.Scalar().size() > max_length) {
    fail_key(key, "must be at most " + std::to_string(max_length) + " characters, got " +
                      std::to_string(v.Scalar().size()));
    return {};
  }
  return v.Scalar();
}

std::string Section::choice(const std::string& key, std::initializer_list<const char*> choices) {
  const YAML::Node v = get(key);
  std::string list;
  for (const char* c : choices) list += std::string(list.empty() ? "" : ", ") + c;
  if (!v.IsDefined()) return *choices.begin();
  if (v.IsScalar()) {
    for (const char* c : choices) {
      if (v.Scalar() == c) return c;
    }
  }
  fail_key(key, "must be one of " + list + ", got " + shown(v));
  return *choices.begin();
}

Section Section::section(const std::string& key) {
  return Section(get(key), name(key), problems_);
}

void Section::finish() const {
  if (!usable_) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.Scalar();
    if (!used_.contains(key)) fail_key(key, "unknown key (misspelt, or not used by this version)");
  }
}

void Section::fail_key(const std::string& key, const std::string& what) const {
  problems_.add(name(key), what);
}

std::string Section::name(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

YAML::Node load_yaml(const std::string& path, const std::string& what) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError({path + ": cannot open the " + what + " file"});
  } catch (const YAML::Exception& e) {
    throw ConfigError({path + ": not valid YAML: " + e.what()});
  }
}

YAML::Node parse_yaml(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError({source + ": not valid YAML: " + e.what()});
  }
}

}  // namespace balancer::yaml_section
