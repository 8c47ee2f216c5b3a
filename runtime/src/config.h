#pragma once
// YAML configuration (config/default.yaml documents every key). Lookups name the file
// and the key path on error; unknown keys are errors, never silently ignored.
#include <yaml-cpp/yaml.h>

#include <set>
#include <string>
#include <vector>

namespace odgs::runtime {

class ConfigSection {
 public:
  ConfigSection(YAML::Node node, std::string file, std::string path);
  bool has(const std::string& key) const;
  // Typed lookups; throw InputError "<file>: key '<path>.<key>' ..." on a missing key or wrong type.
  double get_double(const std::string& key) const;
  int get_int(const std::string& key) const;
  long long get_int64(const std::string& key) const;
  bool get_bool(const std::string& key) const;
  std::string get_string(const std::string& key) const;
  double get_double(const std::string& key, double fallback) const;
  int get_int(const std::string& key, int fallback) const;
  bool get_bool(const std::string& key, bool fallback) const;
  std::string get_string(const std::string& key, const std::string& fallback) const;
  // A list of exactly `count` numbers ("background: [0, 0, 0]").
  std::vector<double> get_doubles(const std::string& key, std::size_t count) const;
  ConfigSection section(const std::string& key) const;
  // The sub-section, or an empty one (every lookup falls back) when the key is absent or
  // has no value ("train:" with every key commented out).
  ConfigSection optional_section(const std::string& key) const;
  // 1-based line of the key in the file (0 when absent), and "key '<path>.<key>'", for
  // errors found after a value was read (ranges, unknown names).
  int line(const std::string& key) const;
  std::string where(const std::string& key) const;
  // 1-based line of the key of this section (or of a sub-section) that `message` names as a
  // word ("ba_window must be >= 1" -> the line of ba_window), preferring keys whose parent
  // sections the message also names; 0 when it names none. Gives the options structs'
  // check() errors, which know the field but not the file, their line.
  int line_of_key_named_in(const std::string& message) const;
  // Throws InputError for any key of this section not in `allowed`.
  void check_keys(const std::set<std::string>& allowed) const;
  const YAML::Node& node() const { return node_; }
  const std::string& file() const { return file_; }

 private:
  YAML::Node child(const std::string& key) const;
  YAML::Node node_;
  std::string file_;
  std::string path_;
};

// The top-level sections a configuration may have (config/default.yaml).
const std::set<std::string>& config_sections();

// Loads a YAML file (InputError with the parser's line on syntax errors). The top level
// must be a mapping of the known sections (or empty); an unknown section, or a key given
// twice in any mapping, is an InputError naming the file and line.
ConfigSection load_config(const std::string& path);
// config/default.yaml of the source tree (compiled-in path), overridable with $ODGS_CONFIG.
std::string default_config_path();

}  // namespace odgs::runtime
