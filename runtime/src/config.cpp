#include "config.h"

#include <cctype>

#include <cstdlib>
#include <filesystem>
#include <map>

#include "odgs/capture/error.h"

namespace odgs::runtime {

ConfigSection::ConfigSection(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

std::string ConfigSection::where(const std::string& key) const {
  return "key '" + (path_.empty() ? key : path_ + "." + key) + "'";
}

bool ConfigSection::has(const std::string& key) const { return node_.IsMap() && node_[key].IsDefined(); }

YAML::Node ConfigSection::child(const std::string& key) const {
  if (!has(key)) throw InputError(file_, 0, where(key) + " is missing");
  return node_[key];
}

template <typename T>
static T convert(const YAML::Node& n, const std::string& file, const std::string& where, const char* type) {
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(file, n.Mark().line + 1, where + " must be " + type);
  }
}

double ConfigSection::get_double(const std::string& key) const { return convert<double>(child(key), file_, where(key), "a number"); }
int ConfigSection::get_int(const std::string& key) const { return convert<int>(child(key), file_, where(key), "an integer"); }
long long ConfigSection::get_int64(const std::string& key) const {
  return convert<long long>(child(key), file_, where(key), "an integer");
}
bool ConfigSection::get_bool(const std::string& key) const { return convert<bool>(child(key), file_, where(key), "true or false"); }
std::string ConfigSection::get_string(const std::string& key) const {
  return convert<std::string>(child(key), file_, where(key), "a string");
}
double ConfigSection::get_double(const std::string& key, double fallback) const { return has(key) ? get_double(key) : fallback; }
int ConfigSection::get_int(const std::string& key, int fallback) const { return has(key) ? get_int(key) : fallback; }
bool ConfigSection::get_bool(const std::string& key, bool fallback) const { return has(key) ? get_bool(key) : fallback; }
std::string ConfigSection::get_string(const std::string& key, const std::string& fallback) const {
  return has(key) ? get_string(key) : fallback;
}

std::vector<double> ConfigSection::get_doubles(const std::string& key, std::size_t count) const {
  const YAML::Node n = child(key);
  const std::string what = "a list of " + std::to_string(count) + " numbers";
  if (!n.IsSequence() || n.size() != count) throw InputError(file_, n.Mark().line + 1, where(key) + " must be " + what);
  std::vector<double> v;
  for (const auto& e : n) v.push_back(convert<double>(e, file_, where(key), what.c_str()));
  return v;
}

int ConfigSection::line(const std::string& key) const { return has(key) ? node_[key].Mark().line + 1 : 0; }

namespace {

bool names_word(const std::string& text, const std::string& word) {
  auto ident = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  for (std::size_t at = text.find(word); !word.empty() && at != std::string::npos; at = text.find(word, at + 1))
    if ((at == 0 || !ident(text[at - 1])) && (at + word.size() == text.size() || !ident(text[at + word.size()])))
      return true;
  return false;
}

struct KeyMatch {
  int line = 0, score = -1;
  std::size_t length = 0;
};

void match_keys(const YAML::Node& node, const std::string& message, int ancestors_named, KeyMatch* best) {
  if (!node.IsMap()) return;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) continue;
    const std::string name = kv.first.Scalar();
    const bool named = names_word(message, name);
    if (named && !kv.second.IsMap()) {
      const int score = ancestors_named;
      if (score > best->score || (score == best->score && name.size() > best->length))
        *best = {static_cast<int>(kv.first.Mark().line) + 1, score, name.size()};
    }
    match_keys(kv.second, message, ancestors_named + (named ? 1 : 0), best);
  }
}

}  // namespace

int ConfigSection::line_of_key_named_in(const std::string& message) const {
  KeyMatch best;
  match_keys(node_, message, 0, &best);
  return best.line;
}

ConfigSection ConfigSection::optional_section(const std::string& key) const {
  if (!has(key) || node_[key].IsNull()) return ConfigSection(YAML::Node(), file_, path_.empty() ? key : path_ + "." + key);
  return section(key);
}

ConfigSection ConfigSection::section(const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsMap()) throw InputError(file_, n.Mark().line + 1, where(key) + " must be a mapping");
  return ConfigSection(n, file_, path_.empty() ? key : path_ + "." + key);
}

void ConfigSection::check_keys(const std::set<std::string>& allowed) const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string k = kv.first.Scalar();  // load_config already refused non-scalar keys
    if (!allowed.count(k)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw InputError(file_, kv.first.Mark().line + 1, "unknown " + where(k) + " (allowed: " + list + ")");
    }
  }
}

const std::set<std::string>& config_sections() {
  static const std::set<std::string> s = {"log", "train", "slam", "capture", "mapper", "node"};
  return s;
}

namespace {

// yaml-cpp keeps both entries of a key given twice (lookups see the first): refuse them.
void check_no_duplicate_keys(const YAML::Node& n, const std::string& file, const std::string& path) {
  if (n.IsSequence()) {
    for (const auto& item : n) check_no_duplicate_keys(item, file, path);
    return;
  }
  if (!n.IsMap()) return;
  std::map<std::string, int> first_line;
  for (const auto& kv : n) {
    const int line = kv.first.Mark().line + 1;
    // A list or mapping used as a key ("? [a, b]: 1", found by fuzzing) names no option.
    if (!kv.first.IsScalar())
      throw InputError(file, line, "a key " + std::string(path.empty() ? "" : "under '" + path + "' ") +
                                       "must be a name, not a list or mapping");
    const std::string k = kv.first.Scalar();
    const std::string where = path.empty() ? k : path + "." + k;
    const auto [it, fresh] = first_line.emplace(k, line);
    if (!fresh)
      throw InputError(file, line, "duplicate key '" + where + "' (first given at line " + std::to_string(it->second) + ")");
    check_no_duplicate_keys(kv.second, file, where);
  }
}

}  // namespace

ConfigSection load_config(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path, 0, "configuration file is missing");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    throw InputError(path, e.mark.line + 1, std::string("YAML syntax error: ") + e.msg);
  }
  if (!root.IsMap() && !root.IsNull()) throw InputError(path, root.Mark().line + 1, "the configuration must be a mapping of sections");
  check_no_duplicate_keys(root, path, "");
  ConfigSection c(root, path, "");
  c.check_keys(config_sections());
  return c;
}

std::string default_config_path() {
  if (const char* env = std::getenv("ODGS_CONFIG")) return env;
  return std::string(ODGS_SOURCE_DIR) + "/config/default.yaml";
}

}  // namespace odgs::runtime
