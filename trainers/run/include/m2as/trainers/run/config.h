// YAML configuration files (docs/design.md#interfaces): typed reads with range checks, `--set key=value`
// overrides, unknown-key detection and the resolved configuration (defaults filled in) that a
// run folder keeps. Every error names the file, the key, what was expected and what was found.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "m2as/core/enum_names.h"

namespace m2as::trainers {

class Config {
 public:
  /// Reads a YAML file; m2as::Error for a missing, empty or unparsable file or a non-map top level. A file whose
  /// top level has `base: OTHER.yaml` (relative to its folder) is OTHER with the file's own keys laid onto it,
  /// map by map (a value or list replaces the base's).
  static Config load(const std::string& path);
  /// Reads a YAML file and applies `--set key=value` overrides in order.
  static Config load(const std::string& path, const std::vector<std::string>& overrides);
  /// Parses YAML text; `source` names it in messages.
  static Config parse(const std::string& yaml, const std::string& source);

  /// `key.path=value` (value parsed as YAML). Applied before reading.
  void apply_override(const std::string& assignment);

  bool has(const std::string& key) const;
  int64_t get_int(const std::string& key, int64_t fallback, int64_t min = std::numeric_limits<int64_t>::min(),
                  int64_t max = std::numeric_limits<int64_t>::max());
  double get_double(const std::string& key, double fallback, double min = -std::numeric_limits<double>::infinity(),
                    double max = std::numeric_limits<double>::infinity());
  bool get_bool(const std::string& key, bool fallback);
  std::string get_string(const std::string& key, const std::string& fallback);
  /// A string from a fixed set of choices.
  std::string get_choice(const std::string& key, const std::string& fallback, const std::vector<std::string>& choices);
  /// An enum by its name in enum_names<E>() (core/enum_names.h): the one table that configs,
  /// checkpoints and messages share.
  template <class E>
  E get_enum(const std::string& key, E fallback) {
    return parse_enum<E>(get_choice(key, enum_name(fallback), enum_choices<E>()), source_ + ": key '" + key + "'");
  }
  /// A list of integers, each in [min, max].
  std::vector<int64_t> get_int_list(const std::string& key, const std::vector<int64_t>& fallback, int64_t min = 1,
                                    int64_t max = std::numeric_limits<int64_t>::max());
  /// A list of strings (e.g. names).
  std::vector<std::string> get_string_list(const std::string& key, const std::vector<std::string>& fallback);
  /// Keys of a map (e.g. per-modality settings); the map itself counts as read.
  std::vector<std::string> map_keys(const std::string& key);
  /// The raw YAML at `key` (a copy), or `fallback` when the key is absent or null: for
  /// structured values (lists of maps, lists of names) that the caller checks itself. The key
  /// and everything under it count as read; the returned node is kept in the resolved config.
  YAML::Node node(const std::string& key, const YAML::Node& fallback = YAML::Node());
  /// Marks each key and everything under it as known without reading it: sections of a shared
  /// file that another command reads (e.g. pretrain ignores `world`, read by generate-data).
  void ignore(const std::vector<std::string>& keys);

  /// Throws m2as::Error naming `key` when `count` items of `bytes_each` bytes would take more than
  /// half of the physical memory (an absurd count is refused before anything is allocated).
  void check_memory(const std::string& key, int64_t count, double bytes_each) const;

  /// Throws m2as::Error naming the first key that no get_* call read (a typo, or a key of
  /// another command's config).
  void check_no_unknown_keys() const;
  /// The same, limited to the keys under the given top-level sections (a command that reads
  /// only some sections of a file shared with other commands).
  void check_no_unknown_keys(const std::vector<std::string>& sections) const;
  /// The configuration as read, defaults included (written to the run folder as config.yaml).
  std::string resolved_yaml() const;
  const std::string& source() const { return source_; }
  /// What a YAML value is, for messages: "nothing", "'text'", "a list" or "a map".
  static std::string describe(const YAML::Node& node);

 private:
  Config(YAML::Node root, std::string source) : root_(root), source_(std::move(source)) {}
  /// load() with the files whose bases are being read (canonical paths), to refuse a cycle.
  static Config load_file(const std::string& path, std::vector<std::string> chain);
  /// One file, without its base.
  static Config read_file(const std::string& path);
  YAML::Node lookup(const std::string& key) const;
  void record(const std::string& key, const YAML::Node& value);
  [[noreturn]] void fail(const std::string& key, const std::string& expected, const YAML::Node& got) const;

  YAML::Node root_;
  YAML::Node resolved_ = YAML::Node(YAML::NodeType::Map);
  std::string source_;
  std::set<std::string> used_;
};

}  // namespace m2as::trainers
