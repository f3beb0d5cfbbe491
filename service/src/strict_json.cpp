// SPDX-License-Identifier: MIT
// Strict JSON: nlohmann's SAX parser (an explicit state stack, no recursion on the input) feeding
// a DOM builder of our own that keeps its own stack of open containers, so a hostile file of
// 600 KB of '[' costs max_depth frames and a clean error, never a stack overflow.
#include "bluenoise/service/strict_json.h"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <utility>
#include <vector>

#include "bluenoise/service/failure.h"

namespace bluenoise::service {
namespace {

using json = nlohmann::json;

constexpr std::size_t kMaxShown = 80;  // longest excerpt of a key or value quoted in a message

/// Cuts `text` to at most `limit` bytes without splitting a UTF-8 sequence.
std::string truncated(std::string text, std::size_t limit) {
  if (text.size() <= limit) return text;
  std::size_t end = limit;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0u) == 0x80u) --end;
  text.resize(end);
  return text + "...";
}

/// Text from nlohmann's error messages may quote raw input bytes ("last read: '...'"): keep
/// printable ASCII, spell everything else as \xNN so the message is valid UTF-8 for the result
/// JSON and the log.
std::string printable_ascii(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte < 0x7F) {
      out += c;
    } else {
      out += fmt::format("\\x{:02x}", static_cast<unsigned>(byte));
    }
  }
  return out;
}

/// A key as shown in messages: JSON-escaped (control characters, quotes), without the quotes.
std::string shown_key(const std::string& key) {
  const std::string escaped = json(key).dump(-1, ' ', false, json::error_handler_t::replace);
  return truncated(escaped.substr(1, escaped.size() - 2), kMaxShown);
}

bool only_whitespace(std::string_view text) {
  return std::all_of(text.begin(), text.end(),
                     [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; });
}

/// SAX handler that builds the DOM with an explicit stack of open containers, enforces the
/// nesting limit, and notes the first duplicate key (parsing goes on, so that a file that is
/// both malformed and has a duplicate key is reported as malformed: not a job at all).
class StrictDomBuilder {
 public:
  StrictDomBuilder(json& root, int max_depth) : root_(root), max_depth_(max_depth) {}

  bool null() { return add(json(nullptr)); }
  bool boolean(bool value) { return add(json(value)); }
  bool number_integer(json::number_integer_t value) { return add(json(value)); }
  bool number_unsigned(json::number_unsigned_t value) { return add(json(value)); }
  bool number_float(json::number_float_t value, const json::string_t& /*text*/) {
    return add(json(value));
  }
  bool string(json::string_t& value) { return add(json(std::move(value))); }
  bool binary(json::binary_t& value) { return add(json::binary(std::move(value))); }

  bool start_object(std::size_t /*elements*/) { return open(json::object()); }
  bool start_array(std::size_t /*elements*/) { return open(json::array()); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }

  bool key(json::string_t& key) {
    const Frame& frame = stack_.back();
    if (duplicate_.empty() && frame.value->contains(key)) {
      const std::string path = path_of_innermost();
      duplicate_ = "duplicate key '" + shown_key(key) + "' " +
                   (path.empty() ? std::string("at the top level") : "in " + path);
    }
    pending_key_ = std::move(key);
    return true;
  }

  bool parse_error(std::size_t position, const std::string& /*last_token*/,
                   const json::exception& error) {
    // what() is "[json.exception.parse_error.101] parse error at line 1, column 5: ...".
    std::string_view what = error.what();
    if (const auto bracket = what.find("] "); what.starts_with("[json.") && bracket != what.npos)
      what.remove_prefix(bracket + 2);
    syntax_error_ = "not valid JSON (byte " + std::to_string(position) +
                    "): " + truncated(printable_ascii(what), 200);
    return false;
  }

  [[nodiscard]] bool too_deep() const { return too_deep_; }
  [[nodiscard]] const std::string& syntax_error() const { return syntax_error_; }
  [[nodiscard]] const std::string& duplicate() const { return duplicate_; }

 private:
  struct Frame {
    json* value;        // the open object or array (stable: see insert())
    std::string key;    // its key in the enclosing object, or
    std::size_t index;  // its index in the enclosing array
  };

  /// "sampling", "a[2].b"; "" for the top level. Built only for a message: storing the whole
  /// path in every frame would cost O(depth^2) on deep input.
  [[nodiscard]] std::string path_of_innermost() const {
    std::string path;
    for (std::size_t i = 1; i < stack_.size(); ++i) {
      // Appended piece by piece: GCC 12 -O3 warns (-Wrestrict, a false positive) on "[" + s.
      if (stack_[i - 1].value->is_array()) {
        path.append(1, '[').append(std::to_string(stack_[i].index)).append(1, ']');
      } else {
        if (!path.empty()) path.append(1, '.');
        path.append(shown_key(stack_[i].key));
      }
    }
    return path;
  }

  /// Stores `value` where the parser is: the root, the next array element, or the pending key.
  /// Pointers to open containers stay valid: only the innermost open container grows, and the
  /// outer ones hold it in a map node or as their last vector element, which does not move
  /// until the inner one is closed.
  json* insert(json&& value, Frame* child) {
    if (stack_.empty()) {
      root_ = std::move(value);
      return &root_;
    }
    Frame& frame = stack_.back();
    if (frame.value->is_array()) {
      if (child != nullptr) child->index = frame.value->size();
      frame.value->push_back(std::move(value));
      return &frame.value->back();
    }
    if (child != nullptr) child->key = pending_key_;
    json& slot = (*frame.value)[pending_key_];
    slot = std::move(value);
    return &slot;
  }

  bool add(json&& value) {
    insert(std::move(value), nullptr);
    return true;
  }

  bool open(json&& container) {
    if (stack_.size() >= static_cast<std::size_t>(std::max(max_depth_, 0))) {
      too_deep_ = true;
      return false;  // stops the parser at once
    }
    Frame frame{nullptr, {}, 0};
    frame.value = insert(std::move(container), &frame);
    stack_.push_back(std::move(frame));
    return true;
  }

  bool close() {
    stack_.pop_back();
    return true;
  }

  json& root_;
  int max_depth_;
  std::vector<Frame> stack_;
  std::string pending_key_;
  bool too_deep_ = false;
  std::string syntax_error_;
  std::string duplicate_;
};

std::string join_choices(std::initializer_list<std::string_view> choices) {
  std::string out;
  std::size_t i = 0;
  for (const std::string_view choice : choices) {
    if (i > 0) out += choices.size() == 2 ? " or " : ", ";
    out += json(std::string(choice)).dump();
    ++i;
  }
  return choices.size() > 2 ? "one of " + out : out;
}

}  // namespace

std::string describe_value(const nlohmann::json& value) {
  if (value.is_object()) return "an object";
  if (value.is_array()) return "an array";
  if (value.is_binary()) return "binary data";
  // Floating-point numbers in their shortest form (1e+12, 1e-09), not dump()'s fixed digits.
  if (value.is_number_float()) {
    std::string text = fmt::format("{}", value.get<double>());
    if (text.find_first_of(".en") == std::string::npos) text += ".0";  // 1.0 stays a float
    return text;
  }
  return truncated(value.dump(-1, ' ', false, json::error_handler_t::replace), kMaxShown);
}

nlohmann::json parse_strict_json(std::string_view text, std::string_view source,
                                 const JsonLimits& limits) {
  const std::string prefix = std::string(source) + ": ";
  if (text.size() > limits.max_bytes) {
    throw JobError(FailureKind::NotAJob, prefix + std::to_string(text.size()) +
                                             " bytes is over the limit of " +
                                             std::to_string(limits.max_bytes) + " bytes");
  }
  if (only_whitespace(text)) throw JobError(FailureKind::NotAJob, prefix + "is empty");
  // The parser takes a NUL byte for the end of the input, so "{...}\0garbage" would pass; JSON
  // text never holds a raw NUL (strings escape it as \u0000).
  if (const std::size_t nul = text.find('\0'); nul != std::string_view::npos)
    throw JobError(FailureKind::NotAJob,
                   prefix + "not valid JSON (a NUL byte at byte " + std::to_string(nul) + ")");

  json root;
  StrictDomBuilder builder(root, limits.max_depth);
  // strict = true: trailing content after the value is a parse error.
  const bool ok = json::sax_parse(text.begin(), text.end(), &builder, json::input_format_t::json,
                                  /*strict=*/true, /*ignore_comments=*/false);
  if (builder.too_deep()) {
    throw JobError(FailureKind::NotAJob,
                   prefix + "nested deeper than " + std::to_string(limits.max_depth) + " levels");
  }
  if (!builder.syntax_error().empty())
    throw JobError(FailureKind::NotAJob, prefix + builder.syntax_error());
  if (!ok) throw JobError(FailureKind::NotAJob, prefix + "not valid JSON");
  if (!builder.duplicate().empty())
    throw JobError(FailureKind::BadJob, prefix + builder.duplicate());
  return root;
}

// ---------------------------------------------------------------------------------------------

ObjectReader::ObjectReader(const nlohmann::json& object, std::string source, std::string path)
    : object_(object), source_(std::move(source)), path_(std::move(path)) {
  if (!object_.is_object()) {
    throw JobError(FailureKind::BadJob,
                   source_ + ": " + (path_.empty() ? std::string("the document") : path_) +
                       " must be a JSON object, not " + describe_value(object_));
  }
}

void ObjectReader::fail(std::string_view key, std::string_view complaint) const {
  std::string name = path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  throw JobError(FailureKind::BadJob, source_ + ": " + name + " " + std::string(complaint));
}

void ObjectReader::allow_only(std::span<const std::string_view> allowed) const {
  for (const auto& [key, value] : object_.items()) {
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
    std::string list;
    for (const std::string_view name : allowed)
      list += (list.empty() ? "" : ", ") + std::string(name);
    throw JobError(FailureKind::BadJob,
                   source_ + ": unknown key '" + shown_key(key) + "' " +
                       (path_.empty() ? std::string("at the top level") : "in " + path_) +
                       " (allowed: " + list + ")");
  }
}

bool ObjectReader::has(std::string_view key) const { return find(key) != nullptr; }

const nlohmann::json* ObjectReader::find(std::string_view key) const {
  const auto it = object_.find(std::string(key));
  return it == object_.end() ? nullptr : &*it;
}

std::string ObjectReader::string(std::string_view key) const {
  std::optional<std::string> value = optional_string(key);
  if (!value) fail(key, "is required");
  return *value;
}

std::optional<std::string> ObjectReader::optional_string(std::string_view key) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  if (!value->is_string()) fail(key, "must be a string, not " + describe_value(*value));
  return value->get<std::string>();
}

std::int64_t ObjectReader::integer(std::string_view key, std::int64_t min, std::int64_t max) const {
  std::optional<std::int64_t> value = optional_integer(key, min, max);
  if (!value) fail(key, "is required");
  return *value;
}

// Integers are JSON numbers written without a fraction or exponent ("1000"). "1000.0" and "1e3"
// are rejected although JSON Schema calls them integers: they are floating point in every JSON
// library, a seed above 2^53 would silently lose bits, and a job generator that writes them is
// better told early. (tests/test_job.cpp lists this as a rule the schema cannot express.)
std::optional<std::int64_t> ObjectReader::optional_integer(std::string_view key, std::int64_t min,
                                                           std::int64_t max) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  const auto complain = [&] {
    fail(key, "must be an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
                  "], not " + describe_value(*value));
  };
  if (!value->is_number_integer()) complain();
  if (value->is_number_unsigned() &&
      value->get<std::uint64_t>() >
          static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
    complain();
  const auto number = value->get<std::int64_t>();
  if (number < min || number > max) complain();
  return number;
}

std::optional<std::uint64_t> ObjectReader::optional_uint64(std::string_view key) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  const bool ok = value->is_number_unsigned() ||
                  (value->is_number_integer() && value->get<std::int64_t>() >= 0);
  if (!ok) {
    fail(key, "must be an integer in [0, " +
                  std::to_string(std::numeric_limits<std::uint64_t>::max()) + "], not " +
                  describe_value(*value));
  }
  return value->get<std::uint64_t>();
}

std::optional<double> ObjectReader::optional_number(std::string_view key, double min,
                                                    double max) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  const double number = value->is_number() ? value->get<double>() : 0.0;
  if (!value->is_number() || !(number >= min && number <= max))
    fail(key,
         fmt::format("must be a number in [{}, {}], not {}", min, max, describe_value(*value)));
  return number;
}

std::optional<double> ObjectReader::optional_positive_number(std::string_view key,
                                                             double max) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  const double number = value->is_number() ? value->get<double>() : 0.0;
  if (!value->is_number() || !(number > 0.0 && number <= max))
    fail(key, fmt::format("must be a number in (0, {}], not {}", max, describe_value(*value)));
  return number;
}

std::optional<bool> ObjectReader::optional_bool(std::string_view key) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  if (!value->is_boolean()) fail(key, "must be true or false, not " + describe_value(*value));
  return value->get<bool>();
}

std::optional<std::string> ObjectReader::optional_enum(
    std::string_view key, std::initializer_list<std::string_view> choices) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  if (value->is_string()) {
    const auto& text = value->get_ref<const std::string&>();
    if (std::find(choices.begin(), choices.end(), text) != choices.end()) return text;
  }
  fail(key, "must be " + join_choices(choices) + ", not " + describe_value(*value));
}

ObjectReader ObjectReader::object(std::string_view key) const {
  std::optional<ObjectReader> reader = optional_object(key);
  if (!reader) fail(key, "is required");
  return *reader;
}

std::optional<ObjectReader> ObjectReader::optional_object(std::string_view key) const {
  const json* value = find(key);
  if (value == nullptr) return std::nullopt;
  if (!value->is_object()) fail(key, "must be an object, not " + describe_value(*value));
  return ObjectReader(*value, source_,
                      path_.empty() ? std::string(key) : path_ + "." + std::string(key));
}

}  // namespace bluenoise::service
