#include "config/yaml_reader.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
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

// "file:line: " for messages ("" without a file name, as fail() has always done).
std::string location(const std::string& source, const YAML::Mark& mark) {
  if (source.empty()) {
    return "";
  }
  return mark.line >= 0 ? source + ":" + std::to_string(mark.line + 1) + ": " : source + ": ";
}

// Follows a relative key path ("a.b[2].c") from `node`. `mark` ends at the deepest part found:
// a map entry's key (the line the key is written on) or a sequence element. True if all of it
// was found. Recursive rather than reassigning a YAML::Node, which would write into the tree.
bool walk(const YAML::Node& node, std::string_view rest, YAML::Mark& mark) {
  if (!rest.empty() && rest.front() == '.') {
    rest.remove_prefix(1);
  }
  if (rest.empty()) {
    return true;
  }
  if (rest.front() == '[') {
    const std::size_t close = rest.find(']');
    std::size_t index = 0;
    const char* first = rest.data() + 1;
    const char* last = rest.data() + (close == std::string_view::npos ? 1 : close);
    const auto [ptr, ec] = std::from_chars(first, last, index);
    if (close == std::string_view::npos || ec != std::errc() || ptr != last || !node.IsSequence() ||
        index >= node.size()) {
      return false;
    }
    const YAML::Node element = node[index];
    mark = element.Mark();
    return walk(element, rest.substr(close + 1), mark);
  }
  const std::size_t end = rest.find_first_of(".[");
  const std::string_view name = rest.substr(0, end);
  if (!node.IsMap()) {
    return false;
  }
  for (const auto& entry : node) {
    if (entry.first.IsScalar() && entry.first.Scalar() == name) {
      mark = entry.first.Mark();
      return walk(entry.second, end == std::string_view::npos ? "" : rest.substr(end), mark);
    }
  }
  return false;
}

// Rejects a key given twice in one map, at any depth. `visited` holds the start positions of the
// collections already checked: an alias is the node it names, which may contain the alias itself.
void check_unique_keys(const YAML::Node& node, const std::string& path, const std::string& source,
                       std::set<int>& visited) {
  if (!node.IsMap() && !node.IsSequence()) {
    return;
  }
  if (node.Mark().pos >= 0 && !visited.insert(node.Mark().pos).second) {
    return;
  }
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      check_unique_keys(node[i], path + "[" + std::to_string(i) + "]", source, visited);
    }
    return;
  }
  std::map<std::string, int, std::less<>> first_line;
  for (const auto& entry : node) {
    if (!entry.first.IsScalar()) {
      check_unique_keys(entry.second, path, source, visited);  // finish() rejects the key
      continue;
    }
    const std::string& key = entry.first.Scalar();
    const std::string child = path.empty() ? key : path + "." + key;
    const auto [first, inserted] = first_line.emplace(key, entry.first.Mark().line);
    if (!inserted) {
      const std::string where = source.empty()
                                    ? "line " + std::to_string(entry.first.Mark().line + 1) + ": "
                                    : location(source, entry.first.Mark());
      throw ConfigError(where + child + ": duplicate key (first at line " +
                        std::to_string(first->second + 1) + ")");
    }
    check_unique_keys(entry.second, child, source, visited);
  }
}

YAML::Node checked_document(YAML::Node document, const std::string& source) {
  std::set<int> visited;
  check_unique_keys(document, "", source, visited);
  return document;
}

YAML::Node parse_file(const std::string& file_path) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(file_path, ec);
  if (std::filesystem::is_directory(status)) {
    throw ConfigError(file_path + ": is a directory, not a YAML file");
  }
  try {
    return YAML::LoadFile(file_path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(file_path + ": cannot open the file" +
                      (std::filesystem::exists(status) ? "" : ": no such file"));
  } catch (const YAML::ParserException& e) {
    throw ConfigError(file_path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  } catch (const std::exception&) {
    // A read error after a successful open: libstdc++'s own text ("basic_filebuf::underflow
    // error reading the file") would not tell the operator what to fix.
    throw ConfigError(file_path + ": cannot read the file");
  }
}

YAML::Node parse_text(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    const std::string where = source.empty() ? "line " : source + ":";
    throw ConfigError(where + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

// End of the key path ("tick.period_s", "min_m[2]") starting at `i` of a message; `i` if none
// starts there.
std::size_t name_end(std::string_view text, std::size_t i) {
  const auto word = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
  };
  if ((i > 0 && (word(text[i - 1]) || text[i - 1] == '.')) ||
      !(std::isalpha(static_cast<unsigned char>(text[i])) != 0 || text[i] == '_')) {
    return i;
  }
  std::size_t end = i;
  while (end < text.size()) {
    if (word(text[end]) || (text[end] == '.' && end + 1 < text.size() && word(text[end + 1]))) {
      ++end;
    } else if (text[end] == '[') {
      std::size_t close = end + 1;
      while (close < text.size() && std::isdigit(static_cast<unsigned char>(text[close])) != 0) {
        ++close;
      }
      if (close == end + 1 || close >= text.size() || text[close] != ']') {
        break;
      }
      end = close + 1;
    } else {
      break;
    }
  }
  return end;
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
  return YamlReader(checked_document(parse_file(file_path), file_path), "", file_path);
}

YamlReader YamlReader::from_string(const std::string& text, const std::string& source) {
  return YamlReader(checked_document(parse_text(text, source), source), "", source);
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
  YAML::Mark mark = node_.Mark();
  if (!key.empty()) {
    (void)walk(node_, key, mark);
  }
  std::string message = location(source_, mark);
  const std::string path = key.empty() ? path_ : key_path(key);
  message += path.empty() ? std::string("(document)") : path;
  message += ": ";
  message += reason;
  throw ConfigError(message);
}

void YamlReader::fail_validation(std::string_view message) const {
  const std::string prefix = path_.empty() ? std::string() : path_ + ".";
  std::size_t first_end = 0;  // end of the name the message starts with (0: none)
  for (std::size_t i = 0; i < message.size();) {
    const std::size_t end = name_end(message, i);
    if (end == i) {
      ++i;
      continue;
    }
    if (i == 0) {
      first_end = end;
    }
    std::string_view name = message.substr(i, end - i);
    if (!prefix.empty() && name.starts_with(prefix)) {
      name.remove_prefix(prefix.size());
    }
    if (holds(name)) {
      std::string reason(message);
      if (i == 0) {
        // The message starts with the key reported: say it once.
        const std::size_t rest = message.find_first_not_of(": ", end);
        reason = rest == std::string_view::npos ? std::string() : std::string(message.substr(rest));
      } else if (first_end != 0 && first_end < message.size() && message[first_end] == ':') {
        // "dt_max_s: must be ..." reported at dt_min_s: "dt_max_s must be ...".
        reason.erase(first_end, 1);
      }
      fail(reason, name);
    }
    i = end;
  }
  fail(message);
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

bool YamlReader::holds(std::string_view relative_path) const {
  YAML::Mark mark = node_.Mark();
  return !relative_path.empty() && walk(node_, relative_path, mark);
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
      // Report at the key itself: a map value starts on the line after its key.
      throw ConfigError(location(source_, entry.first.Mark()) + key_path(key) + ": unknown key" +
                        (known.empty() ? std::string() : " (expected one of: " + known + ")"));
    }
  }
}

}  // namespace cr10::config
