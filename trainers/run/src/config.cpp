// Config: typed YAML reads with key tracking (docs/design.md#interfaces).
#include "m2as/trainers/run/config.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include <unistd.h>

#include "m2as/core/error.h"

namespace m2as::trainers {
namespace {

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string p;
  while (std::getline(ss, p, '.')) parts.push_back(p);
  return parts;
}

// yaml-cpp keeps both entries of a key given twice and reads the first: a second `train:` map
// would be silently ignored. Refused here, at any depth, with the line of the second one.
void refuse_duplicate_keys(const YAML::Node& node, const std::string& source, const std::string& prefix) {
  if (node.IsSequence()) {
    for (size_t i = 0; i < node.size(); ++i) refuse_duplicate_keys(node[i], source, prefix);
    return;
  }
  if (!node.IsMap()) return;
  std::set<std::string> seen;
  for (const auto& entry : node) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : "?";
    const std::string full = prefix.empty() ? key : prefix + "." + key;
    if (!seen.insert(key).second)
      throw Error(
          fmt::format("{}: key '{}' appears twice (again on line {}); yaml-cpp would use the first "
                      "silently, so the file is refused",
                      source, full, entry.first.Mark().line + 1));
    refuse_duplicate_keys(entry.second, source, full);
  }
}

// `over` laid onto `base`: maps merge key by key (recursively), anything else in `over` replaces what `base` has.
YAML::Node merged(const YAML::Node& base, const YAML::Node& over) {
  if (!base.IsDefined() || !base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  YAML::Node out = YAML::Clone(base);
  for (const auto& entry : over) {
    const std::string key = entry.first.Scalar();
    out[key] = merged(base[key], entry.second);
  }
  return out;
}

}  // namespace

std::string Config::describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  return "a map";
}

Config Config::load(const std::string& path) { return load_file(path, {}); }

// A file with `base: OTHER.yaml` is OTHER (its path relative to this file's folder) with this file's keys laid onto it
// (docs/commands.md#config-files); bases may have bases, but not in a cycle.
Config Config::load_file(const std::string& path, std::vector<std::string> chain) {
  const auto canonical = std::filesystem::weakly_canonical(path).string();
  if (std::find(chain.begin(), chain.end(), canonical) != chain.end())
    throw Error(fmt::format("{}: key 'base': the bases form a cycle ({} -> {})", chain.front(),
                            fmt::join(chain, " -> "), canonical));
  chain.push_back(canonical);
  Config c = read_file(path);
  const YAML::Node base = c.root_["base"];
  if (!base.IsDefined()) return c;
  if (!base.IsScalar() || base.Scalar().empty())
    throw Error(
        fmt::format("{}: key 'base': expected the path of another configuration file, got {}", path, describe(base)));
  const auto base_path = (std::filesystem::path(path).parent_path() / base.Scalar()).string();
  if (!std::filesystem::exists(base_path))
    throw Error(
        fmt::format("{}: key 'base': {} does not exist (the path is relative to this file's folder)", path, base_path));
  if (!std::filesystem::is_regular_file(base_path))  // a folder, a device, a pipe: never read as a config
    throw Error(fmt::format("{}: key 'base': {} is not a configuration file", path, base_path));
  const Config parent = load_file(base_path, chain);
  YAML::Node own = YAML::Clone(c.root_);
  own.remove("base");
  return Config(merged(parent.root_, own), path);
}

Config Config::read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open the configuration file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  if (ss.str().find('\0') != std::string::npos)
    throw Error(fmt::format("{}: a binary file, not a YAML configuration (a data set or a checkpoint?)", path));
  if (ss.str().find_first_not_of(" \t\r\n") == std::string::npos)
    throw Error(fmt::format("{}: the configuration file is empty (expected a map of settings, as in configs/)", path));
  return parse(ss.str(), path);
}

void Config::check_memory(const std::string& key, int64_t count, double bytes_each) const {
  const double ram = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
  const double need = static_cast<double>(count) * bytes_each;
  if (need > 0.5 * ram)
    throw Error(
        fmt::format("{}: key '{}': {} would need about {:.1f} GiB of memory ({:.0f} bytes each), more than "
                    "half of this machine's {:.1f} GiB; lower it",
                    source_, key, count, need / (1 << 30), bytes_each, ram / (1 << 30)));
}

Config Config::load(const std::string& path, const std::vector<std::string>& overrides) {
  Config c = load(path);
  for (const auto& o : overrides) c.apply_override(o);
  return c;
}

Config Config::parse(const std::string& yaml, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw Error(fmt::format("{}: not valid YAML: {}", source, e.what()));
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw Error(fmt::format("{}: expected a map of settings at the top level", source));
  refuse_duplicate_keys(root, source, "");
  return Config(root, source);
}

void Config::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw Error(fmt::format("--set '{}': expected key=value", assignment));
  const std::string key = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw Error(fmt::format("--set '{}': value is not valid YAML: {}", assignment, e.what()));
  }
  auto parts = split_key(key);
  // Walk down with fresh handles (yaml-cpp nodes alias; reassigning would rebind).
  std::function<void(YAML::Node, size_t)> set = [&](YAML::Node node, size_t i) {
    if (i + 1 == parts.size()) {
      node[parts[i]] = value;
      return;
    }
    if (!node[parts[i]] || !node[parts[i]].IsMap()) node[parts[i]] = YAML::Node(YAML::NodeType::Map);
    set(node[parts[i]], i + 1);
  };
  set(root_, 0);
}

YAML::Node Config::lookup(const std::string& key) const {
  YAML::Node node = YAML::Clone(root_);
  for (const auto& p : split_key(key)) {
    if (!node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    YAML::Node child = node[p];
    if (!child.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
    node = child;
  }
  return node;
}

bool Config::has(const std::string& key) const {
  auto n = lookup(key);
  return n.IsDefined() && !n.IsNull();
}

void Config::record(const std::string& key, const YAML::Node& value) {
  used_.insert(key);
  auto parts = split_key(key);
  std::function<void(YAML::Node, size_t)> set = [&](YAML::Node node, size_t i) {
    if (i + 1 == parts.size()) {
      node[parts[i]] = value;
      return;
    }
    if (!node[parts[i]]) node[parts[i]] = YAML::Node(YAML::NodeType::Map);
    set(node[parts[i]], i + 1);
  };
  set(resolved_, 0);
}

void Config::fail(const std::string& key, const std::string& expected, const YAML::Node& got) const {
  throw Error(fmt::format("{}: key '{}': expected {}, got {}", source_, key, expected, describe(got)));
}

int64_t Config::get_int(const std::string& key, int64_t fallback, int64_t min, int64_t max) {
  auto n = lookup(key);
  int64_t v = fallback;
  const std::string expected = min == 0 && max == std::numeric_limits<int64_t>::max() ? "a non-negative integer"
                               : min == 1 && max == std::numeric_limits<int64_t>::max()
                                   ? "a positive integer"
                                   : fmt::format("an integer in [{}, {}]", min, max);
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsScalar()) fail(key, expected, n);
    try {
      v = n.as<int64_t>();
    } catch (const YAML::Exception&) {
      fail(key, expected, n);
    }
  }
  if (v < min || v > max) fail(key, expected, YAML::Node(std::to_string(v)));
  record(key, YAML::Node(v));
  return v;
}

double Config::get_double(const std::string& key, double fallback, double min, double max) {
  auto n = lookup(key);
  double v = fallback;
  std::string expected = "a number";
  if (std::isfinite(min) && std::isfinite(max))
    expected = fmt::format("a number in [{}, {}]", min, max);
  else if (std::isfinite(min))
    expected = fmt::format("a number >= {}", min);
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsScalar()) fail(key, expected, n);
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, expected, n);
    }
  }
  if (!(v >= min && v <= max)) fail(key, expected, YAML::Node(fmt::format("{}", v)));
  record(key, YAML::Node(v));
  return v;
}

bool Config::get_bool(const std::string& key, bool fallback) {
  auto n = lookup(key);
  bool v = fallback;
  if (n.IsDefined() && !n.IsNull()) {
    try {
      v = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(key, "true or false", n);
    }
  }
  record(key, YAML::Node(v));
  return v;
}

std::string Config::get_string(const std::string& key, const std::string& fallback) {
  auto n = lookup(key);
  std::string v = fallback;
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsScalar()) fail(key, "a string", n);
    v = n.Scalar();
  }
  record(key, YAML::Node(v));
  return v;
}

std::string Config::get_choice(const std::string& key, const std::string& fallback,
                               const std::vector<std::string>& choices) {
  auto n = lookup(key);
  std::string v = fallback;
  std::string expected = "one of";
  for (size_t i = 0; i < choices.size(); ++i) expected += (i ? ", " : " ") + choices[i];
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsScalar()) fail(key, expected, n);
    v = n.Scalar();
  }
  if (std::find(choices.begin(), choices.end(), v) == choices.end()) fail(key, expected, YAML::Node(v));
  record(key, YAML::Node(v));
  return v;
}

std::vector<int64_t> Config::get_int_list(const std::string& key, const std::vector<int64_t>& fallback, int64_t min,
                                          int64_t max) {
  auto n = lookup(key);
  std::vector<int64_t> v = fallback;
  const std::string expected = fmt::format("a list of integers in [{}, {}]", min, max);
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsSequence()) fail(key, expected, n);
    v.clear();
    for (const auto& item : n) {
      try {
        v.push_back(item.as<int64_t>());
      } catch (const YAML::Exception&) {
        fail(key, expected, item);
      }
    }
  }
  for (int64_t x : v)
    if (x < min || x > max) fail(key, expected, YAML::Node(std::to_string(x)));
  YAML::Node list(YAML::NodeType::Sequence);
  for (int64_t x : v) list.push_back(x);
  list.SetStyle(YAML::EmitterStyle::Flow);
  record(key, list);
  return v;
}

std::vector<std::string> Config::get_string_list(const std::string& key, const std::vector<std::string>& fallback) {
  auto n = lookup(key);
  std::vector<std::string> v = fallback;
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsSequence()) fail(key, "a list of strings", n);
    v.clear();
    for (const auto& item : n) {
      if (!item.IsScalar()) fail(key, "a list of strings", item);
      v.push_back(item.Scalar());
    }
  }
  YAML::Node list(YAML::NodeType::Sequence);
  for (const auto& s : v) list.push_back(s);
  list.SetStyle(YAML::EmitterStyle::Flow);
  record(key, list);
  return v;
}

std::vector<std::string> Config::map_keys(const std::string& key) {
  auto n = lookup(key);
  std::vector<std::string> keys;
  if (!n.IsDefined() || n.IsNull()) return keys;
  if (!n.IsMap()) fail(key, "a map", n);
  for (const auto& kv : n) keys.push_back(kv.first.as<std::string>());
  used_.insert(key + ".*");  // children are read individually; the map itself is known
  return keys;
}

YAML::Node Config::node(const std::string& key, const YAML::Node& fallback) {
  auto n = lookup(key);
  YAML::Node v = n.IsDefined() && !n.IsNull() ? n : fallback;
  used_.insert(key);
  if (v.IsDefined() && !v.IsNull()) record(key, v);
  return v;
}

void Config::ignore(const std::vector<std::string>& keys) {
  for (const auto& k : keys) used_.insert(k);
}

void Config::check_no_unknown_keys() const { check_no_unknown_keys(std::vector<std::string>{}); }

void Config::check_no_unknown_keys(const std::vector<std::string>& sections) const {
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& node,
                                                                        const std::string& prefix) {
    for (const auto& kv : node) {
      const std::string key = (prefix.empty() ? "" : prefix + ".") + kv.first.as<std::string>();
      if (used_.count(key)) continue;
      if (kv.second.IsMap()) {
        walk(kv.second, key);
        continue;
      }
      throw Error(
          fmt::format("{}: unknown key '{}' (a typo? the files in configs/ and experiments/ show the keys "
                      "each command reads)",
                      source_, key));
    }
  };
  if (sections.empty()) return walk(root_, "");
  const YAML::Node& root = root_;
  for (const auto& s : sections) {
    const YAML::Node section = root[s];
    if (!section.IsDefined() || used_.count(s)) continue;
    if (section.IsMap())
      walk(section, s);
    else if (!section.IsNull())
      throw Error(fmt::format("{}: key '{}': expected a map of settings, got {}", source_, s, describe(section)));
  }
}

std::string Config::resolved_yaml() const {
  YAML::Emitter out;
  out << resolved_;
  return std::string(out.c_str()) + "\n";
}

}  // namespace m2as::trainers
