#pragma once
// YAML configuration (config/default.yaml documents every key). Lookups name the file
// and the key path on error; unknown keys are errors, never silently ignored.
#include <yaml-cpp/yaml.h>

#include <set>
#include <string>

namespace odgs::runtime {

class ConfigSection {
 public:
  ConfigSection(YAML::Node node, std::string file, std::string path);
  bool has(const std::string& key) const;
  // Typed lookups; throw InputError "<file>: key '<path>.<key>' ..." on a missing key or wrong type.
  double get_double(const std::string& key) const;
  int get_int(const std::string& key) const;
  bool get_bool(const std::string& key) const;
  std::string get_string(const std::string& key) const;
  double get_double(const std::string& key, double fallback) const;
  int get_int(const std::string& key, int fallback) const;
  bool get_bool(const std::string& key, bool fallback) const;
  std::string get_string(const std::string& key, const std::string& fallback) const;
  ConfigSection section(const std::string& key) const;
  // Throws InputError for any key of this section not in `allowed`.
  void check_keys(const std::set<std::string>& allowed) const;
  const YAML::Node& node() const { return node_; }
  const std::string& file() const { return file_; }

 private:
  YAML::Node child(const std::string& key) const;
  std::string where(const std::string& key) const;
  YAML::Node node_;
  std::string file_;
  std::string path_;
};

// Loads a YAML file (InputError with the parser's line on syntax errors).
ConfigSection load_config(const std::string& path);
// config/default.yaml of the source tree (compiled-in path), overridable with $ODGS_CONFIG.
std::string default_config_path();

}  // namespace odgs::runtime
