#include "config/yaml_reader.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>
#include <utility>

namespace cr10::config {
namespace {

std::string node_kind(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map:
      return "a map";
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Null:
      return "nothing";
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
    case YAML::NodeType::Undefined:
      break;
  }
  return "an undefined node";
}

// Parses a whole scalar as a double; rejects partial matches. A leading '+' is accepted.
std::optional<double> parse_double(std::string_view text) {
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
  }
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || text.empty()) {
    return std::nullopt;
  }
  return value;
}

std::optional<std::int64_t> parse_int(std::string_view text) {
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
  }
  std::int64_t value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value, 10);
  if (ec != std::errc() || ptr != end || text.empty()) {
    return std::nullopt;
  }
  return value;
}

std::string join_choices(std::initializer_list<std::string_view> choices) {
  std::string out;
  for (const std::string_view c : choices) {
    if (!out.empty()) {
      out += ", ";
    }
    out += c;
  }
  return out;
}

}  // namespace

std::string format_number(double value) {
  std::array<char, 64> buffer{};
  const auto [ptr, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  if (ec != std::errc()) {
    return "?";
  }
  return std::string(buffer.data(), ptr);
}

YamlReader::YamlReader(YAML::Node node, std::string path, std::string source)
    : node_(std::move(node)),
      path_(std::move(path)),
      source_(std::move(source)),
      seen_(std::make_shared<std::set<std::string, std::less<>>>()) {}

YamlReader YamlReader::from_file(const std::string& file_path) {
  try {
    return YamlReader(YAML::LoadFile(file_path), "", file_path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(file_path + ": cannot open the file");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(file_path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

YamlReader YamlReader::from_string(const std::string& text, const std::string& source) {
  try {
    return YamlReader(YAML::Load(text), "", source);
  } catch (const YAML::ParserException& e) {
    const std::string where = source.empty() ? "line " : source + ":";
    throw ConfigError(where + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

std::string YamlReader::key_path(std::string_view key) const {
  if (path_.empty()) {
    return std::string(key);
  }
  std::string out = path_;
  out += '.';
  out += key;
  return out;
}

void YamlReader::fail(std::string_view reason, std::string_view key) const {
  std::string message;
  if (!source_.empty()) {
    message += source_;
    const YAML::Mark mark = node_.Mark();
    if (mark.line >= 0) {
      message += ":" + std::to_string(mark.line + 1);
    }
    message += ": ";
  }
  const std::string path = key.empty() ? path_ : key_path(key);
  message += path.empty() ? std::string("(document)") : path;
  message += ": ";
  message += reason;
  throw ConfigError(message);
}

bool YamlReader::is_map() const noexcept {
  return node_.IsMap();
}
bool YamlReader::is_sequence() const noexcept {
  return node_.IsSequence();
}
bool YamlReader::is_scalar() const noexcept {
  return node_.IsScalar();
}

void YamlReader::require_map() const {
  if (!node_.IsMap()) {
    fail("expected a map, got " + node_kind(node_));
  }
}

YAML::Node YamlReader::lookup(std::string_view key) const {
  require_map();
  seen_->emplace(key);
  // Indexing a const node never inserts; a missing key gives an invalid (undefined) node.
  const YAML::Node& const_node = node_;
  return const_node[std::string(key)];
}

bool YamlReader::has(std::string_view key) const {
  const YAML::Node child = lookup(key);
  return child.IsDefined();
}

YamlReader YamlReader::required(std::string_view key) const {
  const YAML::Node child = lookup(key);
  if (!child.IsDefined()) {
    fail("required key is missing", key);
  }
  return YamlReader(child, key_path(key), source_);
}

YamlReader YamlReader::child(std::string_view key) const {
  return required(key);
}

YamlReader YamlReader::map(std::string_view key) const {
  YamlReader r = required(key);
  r.require_map();
  return r;
}

std::optional<YamlReader> YamlReader::optional_map(std::string_view key) const {
  if (!has(key)) {
    return std::nullopt;
  }
  return map(key);
}

YamlReader YamlReader::sequence(std::string_view key, std::size_t expected_length) const {
  YamlReader r = required(key);
  if (!r.node_.IsSequence()) {
    r.fail("expected a sequence, got " + node_kind(r.node_));
  }
  if (expected_length != 0 && r.node_.size() != expected_length) {
    r.fail("expected " + std::to_string(expected_length) + " elements, got " +
           std::to_string(r.node_.size()));
  }
  return r;
}

std::size_t YamlReader::size() const noexcept {
  return node_.size();
}

YamlReader YamlReader::at(std::size_t index) const {
  if (!node_.IsSequence()) {
    fail("expected a sequence, got " + node_kind(node_));
  }
  if (index >= node_.size()) {
    fail("has no element " + std::to_string(index));
  }
  const YAML::Node& const_node = node_;
  return YamlReader(const_node[index], path_ + "[" + std::to_string(index) + "]", source_);
}

double YamlReader::as_double(Range range) const {
  if (!node_.IsScalar()) {
    fail("expected a number, got " + node_kind(node_));
  }
  const std::optional<double> value = parse_double(node_.Scalar());
  if (!value) {
    fail("expected a number, got " + node_kind(node_));
  }
  if (!std::isfinite(*value)) {
    fail(node_.Scalar() + " is not a finite number");
  }
  if (!(*value >= range.min && *value <= range.max)) {
    fail(format_number(*value) + " is out of range [" + format_number(range.min) + ", " +
         format_number(range.max) + "]");
  }
  return *value;
}

double YamlReader::element_double(std::size_t index, Range range) const {
  return at(index).as_double(range);
}

double YamlReader::get_double(std::string_view key, Range range) const {
  return required(key).as_double(range);
}

double YamlReader::get_double_or(std::string_view key, Range range, double fallback) const {
  return has(key) ? get_double(key, range) : fallback;
}

std::int64_t YamlReader::get_int(std::string_view key, std::int64_t min, std::int64_t max) const {
  const YamlReader r = required(key);
  const std::optional<std::int64_t> value =
      r.node_.IsScalar() ? parse_int(r.node_.Scalar()) : std::nullopt;
  if (!value) {
    r.fail("expected an integer, got " + node_kind(r.node_));
  }
  if (*value < min || *value > max) {
    r.fail(std::to_string(*value) + " is out of range [" + std::to_string(min) + ", " +
           std::to_string(max) + "]");
  }
  return *value;
}

std::int64_t YamlReader::get_int_or(std::string_view key, std::int64_t min, std::int64_t max,
                                    std::int64_t fallback) const {
  return has(key) ? get_int(key, min, max) : fallback;
}

bool YamlReader::get_bool(std::string_view key) const {
  const YamlReader r = required(key);
  if (r.node_.IsScalar()) {
    const std::string& s = r.node_.Scalar();
    if (s == "true") {
      return true;
    }
    if (s == "false") {
      return false;
    }
  }
  r.fail("expected true or false, got " + node_kind(r.node_));
}

bool YamlReader::get_bool_or(std::string_view key, bool fallback) const {
  return has(key) ? get_bool(key) : fallback;
}

std::string YamlReader::get_string(std::string_view key) const {
  const YamlReader r = required(key);
  if (!r.node_.IsScalar()) {
    r.fail("expected a string, got " + node_kind(r.node_));
  }
  return r.node_.Scalar();
}

std::string YamlReader::get_string_or(std::string_view key, std::string fallback) const {
  return has(key) ? get_string(key) : std::move(fallback);
}

std::string YamlReader::get_choice(std::string_view key,
                                   std::initializer_list<std::string_view> choices) const {
  std::string value = get_string(key);
  for (const std::string_view c : choices) {
    if (value == c) {
      return value;
    }
  }
  required(key).fail("'" + value + "' is not one of: " + join_choices(choices));
}

std::string YamlReader::get_choice_or(std::string_view key,
                                      std::initializer_list<std::string_view> choices,
                                      std::string fallback) const {
  return has(key) ? get_choice(key, choices) : std::move(fallback);
}

void YamlReader::finish() const {
  require_map();
  for (const auto& entry : node_) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    if (seen_->find(key) == seen_->end()) {
      std::string known;
      for (const std::string& k : *seen_) {
        known += known.empty() ? "" : ", ";
        known += k;
      }
      // Report at the entry itself so that the line number points at the unknown key.
      const YamlReader entry_reader(entry.second, key_path(key), source_);
      entry_reader.fail("unknown key" +
                        (known.empty() ? std::string() : " (expected one of: " + known + ")"));
    }
  }
}

}  // namespace cr10::config
