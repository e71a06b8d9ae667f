#pragma once
// Strict, typed reading of YAML configuration.
//
// A YamlReader wraps one YAML node together with its key path from the document root
// ("model.limits", "model.joints[2]"). Getters check the type and the range of each value and
// throw ConfigError with the full key path and the reason, e.g.
//   cr10_model.yaml:41: model.limits.qd_max_radps[2]: 7.5 is out of range [0.01, 6.28]
// Every key a getter (or has()) asks for is remembered; finish() then rejects any other key of
// the map, so typos are errors instead of silently ignored settings. A key given twice in one map
// (at any depth) is rejected when the document is parsed: yaml-cpp keeps both entries and a
// lookup finds the first, so the second would be silently ignored.
//
// Typical use by a section loader:
//   const YamlReader root = YamlReader::from_file(path);
//   const YamlReader core = root.map("core");
//   settings.period_s = core.get_double("period_s", {0.001, 0.05});
//   settings.mode = core.get_choice_or("mode", {"direct", "paper", "humanized"}, "humanized");
//   core.finish();
//
// Configuration time only: readers allocate and throw. Never use them in the tick.
#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "hal_codec/field_range.hpp"

namespace cr10::config {

//! A configuration error; what() names the source, the key path and the reason.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! Closed interval [min, max] a number must lie in: the codecs' FieldRange, so that a range a
//! struct declares beside itself (hal_codec) is read with as it is.
using Range = hal::FieldRange;

//! A YAML node with its key path; see the file comment. Copies share the set of keys asked for.
class YamlReader {
 public:
  //! Wraps `node` found at `path` ("" for the document root). @param source file name used as
  //! the prefix of error messages ("" for none).
  YamlReader(YAML::Node node, std::string path, std::string source = "");

  //! Parses a file. Throws ConfigError (file name, line, reason) if it cannot be read or parsed,
  //! or if a map holds a key twice.
  [[nodiscard]] static YamlReader from_file(const std::string& file_path);
  //! Parses YAML text (same checks as from_file); `source` names it in error messages.
  [[nodiscard]] static YamlReader from_string(const std::string& text,
                                              const std::string& source = "");

  //! Key path of this node from the root ("" for the root).
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  //! The file name given at construction ("" for none).
  [[nodiscard]] const std::string& source() const noexcept { return source_; }
  //! The wrapped node.
  [[nodiscard]] const YAML::Node& node() const noexcept { return node_; }
  //! Key path of a child key: path() + "." + key.
  [[nodiscard]] std::string key_path(std::string_view key) const;

  //! True if this map holds `key`; marks the key as known for finish().
  [[nodiscard]] bool has(std::string_view key) const;
  //! True if the relative key path ("min_m[2]", "dobot.host") names a node below this one.
  //! Does not mark keys as known.
  [[nodiscard]] bool holds(std::string_view relative_path) const;
  //! True if the wrapped node is a map / a sequence / a scalar.
  [[nodiscard]] bool is_map() const noexcept;
  [[nodiscard]] bool is_sequence() const noexcept;
  [[nodiscard]] bool is_scalar() const noexcept;

  //! Required child map. Throws if missing or not a map.
  [[nodiscard]] YamlReader map(std::string_view key) const;
  //! Optional child map: nullopt if the key is absent; throws if present but not a map.
  [[nodiscard]] std::optional<YamlReader> optional_map(std::string_view key) const;
  //! Required child of any node type (for keys that may be a scalar or a map).
  [[nodiscard]] YamlReader child(std::string_view key) const;
  //! Required child sequence. @param expected_length required element count, 0 for any.
  [[nodiscard]] YamlReader sequence(std::string_view key, std::size_t expected_length = 0) const;
  //! Number of elements of this sequence (or entries of this map).
  [[nodiscard]] std::size_t size() const noexcept;
  //! Element `index` of this sequence, with path "path[index]".
  [[nodiscard]] YamlReader at(std::size_t index) const;

  //! Required finite number within `range`.
  [[nodiscard]] double get_double(std::string_view key, Range range) const;
  //! Optional finite number within `range`; `fallback` if the key is absent.
  [[nodiscard]] double get_double_or(std::string_view key, Range range, double fallback) const;
  //! Required integer within [min, max] (decimal notation only).
  [[nodiscard]] std::int64_t get_int(std::string_view key, std::int64_t min,
                                     std::int64_t max) const;
  //! Optional integer within [min, max]; `fallback` if absent.
  [[nodiscard]] std::int64_t get_int_or(std::string_view key, std::int64_t min, std::int64_t max,
                                        std::int64_t fallback) const;
  //! Required boolean (true/false).
  [[nodiscard]] bool get_bool(std::string_view key) const;
  //! Optional boolean; `fallback` if absent.
  [[nodiscard]] bool get_bool_or(std::string_view key, bool fallback) const;
  //! Required string scalar.
  [[nodiscard]] std::string get_string(std::string_view key) const;
  //! Optional string scalar; `fallback` if absent.
  [[nodiscard]] std::string get_string_or(std::string_view key, std::string fallback) const;
  //! Required string that must be one of `choices`.
  [[nodiscard]] std::string get_choice(std::string_view key,
                                       std::initializer_list<std::string_view> choices) const;
  //! Optional choice; `fallback` if absent.
  [[nodiscard]] std::string get_choice_or(std::string_view key,
                                          std::initializer_list<std::string_view> choices,
                                          std::string fallback) const;

  //! Required sequence of exactly N finite numbers, each within `range`.
  template <int N>
  [[nodiscard]] Eigen::Matrix<double, N, 1> get_vector(std::string_view key, Range range) const {
    const YamlReader seq = sequence(key, static_cast<std::size_t>(N));
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) {
      v[i] = seq.element_double(static_cast<std::size_t>(i), range);
    }
    return v;
  }
  //! Optional vector of N numbers; `fallback` if absent.
  template <int N>
  [[nodiscard]] Eigen::Matrix<double, N, 1> get_vector_or(
      std::string_view key, Range range, const Eigen::Matrix<double, N, 1>& fallback) const {
    return has(key) ? get_vector<N>(key, range) : fallback;
  }

  //! This node read as a finite number within `range` (for sequence elements).
  [[nodiscard]] double as_double(Range range) const;

  //! Throws ConfigError naming the first key of this map that nothing asked for.
  void finish() const;
  //! Throws ConfigError "<source>:<line>: <path>: <reason>", or "<source>:<line>: <path>.<key>:
  //! <reason>" when `key` (a relative key path such as "q_rad[2]") is given; the line is the
  //! key's own when this node holds it, else this node's.
  [[noreturn]] void fail(std::string_view reason, std::string_view key = {}) const;
  //! Throws ConfigError for `message` of a validate() function (e.g. "dt_max_s: must be in
  //! (dt_min_s, 1] s"): at the first key the message names that this document gives (the
  //! constraint involves it), else at this node. A "<path>." prefix of the names is optional.
  [[noreturn]] void fail_validation(std::string_view message) const;

 private:
  [[nodiscard]] YAML::Node lookup(std::string_view key) const;
  [[nodiscard]] YamlReader required(std::string_view key) const;
  [[nodiscard]] double element_double(std::size_t index, Range range) const;
  void require_map() const;

  YAML::Node node_;
  std::string path_;
  std::string source_;
  std::shared_ptr<std::set<std::string, std::less<>>> seen_;
};

//! Shortest decimal text that reads back as the same double (for messages).
[[nodiscard]] std::string format_number(double value);

}  // namespace cr10::config
