// SPDX-License-Identifier: MIT
#include "ply_format.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cstring>
#include <limits>
#include <optional>
#include <system_error>
#include <utility>

namespace bluenoise::detail {

std::string show(std::string_view s) {
  // clang-format off
  static constexpr std::string_view kKeywords[] = {
      "ply", "format", "ascii", "binary_little_endian", "binary_big_endian", "element",
      "property", "list", "end_header", "comment", "obj_info", "vertex", "face", "edge",
      "tristrips", "vertex_indices", "vertex_index", "OFF", "solid", "endsolid", "facet",
      "normal", "outer", "loop", "endloop", "endfacet"};
  // clang-format on
  std::string out;
  if (std::find(std::begin(kKeywords), std::end(kKeywords), s) != std::end(kKeywords)) {
    out.push_back('\'');
    out.append(s);
    out.push_back('\'');
  } else if (s.empty()) {
    out = "an empty word";
  } else {
    out = "a ";
    out.append(std::to_string(s.size()));
    out.append("-byte word");
  }
  return out;
}

bool is_space_or_eol(char c) {
  return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\n' || c == '\r';
}

std::string_view take_token(std::string_view& rest) {
  std::size_t i = 0;
  while (i < rest.size() && is_space_or_eol(rest[i])) ++i;
  std::size_t j = i;
  while (j < rest.size() && !is_space_or_eol(rest[j])) ++j;
  const std::string_view token = rest.substr(i, j - i);
  rest.remove_prefix(j);
  return token;
}

bool LineScanner::next(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  if (endings_ == Endings::LfOnly) {
    std::size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = std::min(end + 1, text_.size());
  } else {
    std::size_t end = pos_;
    while (end < text_.size() && text_[end] != '\n' && text_[end] != '\r') ++end;
    line = text_.substr(pos_, end - pos_);
    pos_ = end;
    if (pos_ < text_.size()) {
      if (text_[pos_] == '\r' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '\n') ++pos_;
      ++pos_;
    }
  }
  ++line_;
  return true;
}

bool LineScanner::next_content(std::string_view& line) {
  while (next(line)) {
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    std::string_view probe = line;
    if (!take_token(probe).empty()) return true;
  }
  return false;
}

namespace {

/// Parses an element count; see PlyHeaderRules::count_prefix.
bool parse_count(std::string_view token, bool prefix, std::int64_t& out) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') {
    ++first;
    if (prefix && first != last && *first == '-') return false;
  }
  const auto [ptr, ec] = std::from_chars(first, last, out);
  if (ec != std::errc() || first == last) return false;
  return prefix || ptr == last;
}

}  // namespace

std::optional<PlyScalar> ply_scalar(std::string_view s) {
  if (s == "char" || s == "int8") return PlyScalar::Int8;
  if (s == "uchar" || s == "uint8") return PlyScalar::Uint8;
  if (s == "short" || s == "int16") return PlyScalar::Int16;
  if (s == "ushort" || s == "uint16") return PlyScalar::Uint16;
  if (s == "int" || s == "int32") return PlyScalar::Int32;
  if (s == "uint" || s == "uint32") return PlyScalar::Uint32;
  if (s == "float" || s == "float32") return PlyScalar::Float32;
  if (s == "double" || s == "float64") return PlyScalar::Float64;
  return std::nullopt;
}

std::size_t ply_scalar_bytes(PlyScalar t) {
  switch (t) {
    case PlyScalar::Int8:
    case PlyScalar::Uint8:
      return 1;
    case PlyScalar::Int16:
    case PlyScalar::Uint16:
      return 2;
    case PlyScalar::Int32:
    case PlyScalar::Uint32:
    case PlyScalar::Float32:
      return 4;
    case PlyScalar::Float64:
      return 8;
  }
  return 1;
}

namespace {

/// A 'property' line after its keyword: a scalar or a list, and its name. On failure returns the
/// issue (with the offending type in `token` where the issue names one).
std::optional<PlyHeaderIssue> parse_property(std::string_view rest, const PlyHeaderRules& rules,
                                             PlyProperty& p, std::string_view& token) {
  const std::string_view type = take_token(rest);
  if (type == "list") {
    p.is_list = true;
    const auto count_type = ply_scalar(take_token(rest));
    const auto item_type = ply_scalar(take_token(rest));
    if (!count_type || !item_type) return PlyHeaderIssue::BadListType;
    if (*count_type == PlyScalar::Float32 || *count_type == PlyScalar::Float64)
      return PlyHeaderIssue::ListCountNotInteger;
    p.count_type = *count_type;
    p.type = *item_type;
  } else {
    const auto t = ply_scalar(type);
    if (!t) {
      token = type;
      return PlyHeaderIssue::UnknownPropertyType;
    }
    p.type = *t;
  }
  p.name = std::string(take_token(rest));
  if (p.name.empty() && (!p.is_list || rules.list_needs_name))
    return PlyHeaderIssue::PropertyWithoutName;
  return std::nullopt;
}

}  // namespace

bool parse_ply_header(std::string_view text, const PlyHeaderRules& rules, PlyHeader& header,
                      PlyHeaderError& error) {
  LineScanner lines(
      text, rules.lf_lines ? LineScanner::Endings::LfOnly : LineScanner::Endings::AnyEnding);
  std::string_view line;
  auto fail = [&](PlyHeaderIssue issue, std::string_view token = {}) {
    error.issue = issue;
    error.line = lines.line_number();
    error.text = std::string(line);
    error.token = std::string(token);
    return false;
  };
  header = PlyHeader{};
  const bool have_line = lines.next(line);
  if (rules.exact_magic) {
    if (!have_line || line != "ply") return fail(PlyHeaderIssue::NoMagic);
  } else {
    std::string_view first = line;
    if (take_token(first) != "ply") return fail(PlyHeaderIssue::NoMagic);
  }
  bool have_format = false;
  while (true) {
    if (!lines.next(line)) {
      line = {};
      const bool ok = fail(PlyHeaderIssue::NoEndHeader);
      error.line = 0;
      return ok;
    }
    std::string_view rest = line;
    const std::string_view kw = take_token(rest);
    if (kw.empty() || kw == "comment" || kw == "obj_info") continue;
    if (kw == "end_header") break;
    if (kw == "format") {
      const std::string_view f = take_token(rest);
      if (f == "ascii") {
        header.format = PlyFormat::Ascii;
      } else if (f == "binary_little_endian") {
        header.format = PlyFormat::BinaryLittle;
      } else if (f == "binary_big_endian") {
        header.format = PlyFormat::BinaryBig;
      } else {
        return fail(PlyHeaderIssue::UnknownFormat, f);
      }
      have_format = true;
    } else if (kw == "element") {
      PlyElement e;
      e.name = std::string(take_token(rest));
      const std::string_view count = take_token(rest);
      std::int64_t n = 0;
      if (e.name.empty() || !parse_count(count, rules.count_prefix, n))
        return fail(PlyHeaderIssue::BadElement);
      if (n < 0) return fail(PlyHeaderIssue::NegativeCount, e.name);
      e.count = static_cast<std::uint64_t>(n);
      e.line = lines.line_number();
      header.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (header.elements.empty()) return fail(PlyHeaderIssue::PropertyBeforeElement);
      PlyProperty p;
      std::string_view token;
      if (const auto issue = parse_property(rest, rules, p, token)) return fail(*issue, token);
      header.elements.back().properties.push_back(std::move(p));
    } else {
      return fail(PlyHeaderIssue::UnknownKeyword, kw);
    }
  }
  if (!have_format) {
    line = {};
    const bool ok = fail(PlyHeaderIssue::NoFormat);
    error.line = 0;
    return ok;
  }
  header.header_lines = lines.line_number();
  header.body_offset = lines.position();
  return true;
}

PlyBinaryReader::PlyBinaryReader(std::string_view data, bool big_endian)
    : p_(reinterpret_cast<const unsigned char*>(data.data())),
      end_(p_ + data.size()),
      swap_(big_endian != (std::endian::native == std::endian::big)) {}

bool PlyBinaryReader::read(PlyScalar t, double& out) {
  const std::size_t n = ply_scalar_bytes(t);
  if (static_cast<std::size_t>(end_ - p_) < n) return false;
  switch (t) {
    case PlyScalar::Int8:
      out = static_cast<std::int8_t>(*p_);
      break;
    case PlyScalar::Uint8:
      out = *p_;
      break;
    case PlyScalar::Int16:
      out = load_bytes<std::int16_t>(p_, swap_);
      break;
    case PlyScalar::Uint16:
      out = load_bytes<std::uint16_t>(p_, swap_);
      break;
    case PlyScalar::Int32:
      out = load_bytes<std::int32_t>(p_, swap_);
      break;
    case PlyScalar::Uint32:
      out = load_bytes<std::uint32_t>(p_, swap_);
      break;
    case PlyScalar::Float32:
      out = load_bytes<float>(p_, swap_);
      break;
    case PlyScalar::Float64:
      out = load_bytes<double>(p_, swap_);
      break;
  }
  p_ += n;
  return true;
}

bool PlyBinaryReader::skip(std::uint64_t bytes) {
  if (static_cast<std::uint64_t>(end_ - p_) < bytes) return false;
  p_ += bytes;
  return true;
}

bool PlyAsciiReader::read(double& out, std::string_view& bad) {
  bad = {};
  while (pos_ < data_.size()) {
    const char c = data_[pos_];
    if (c == '\n' || c == '\r') {
      if (c == '\r' && pos_ + 1 < data_.size() && data_[pos_ + 1] == '\n') ++pos_;
      ++pos_;
      ++line_;
    } else if (is_space_or_eol(c)) {
      ++pos_;
    } else {
      break;
    }
  }
  if (pos_ >= data_.size()) return false;
  const std::size_t start = pos_;
  while (pos_ < data_.size() && !is_space_or_eol(data_[pos_])) ++pos_;
  const std::string_view token = data_.substr(start, pos_ - start);
  const char* first = token.data();
  const char* last = first + token.size();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, out, std::chars_format::general);
  if (ec != std::errc() || ptr != last || first == last) {
    bad = token;
    out = std::numeric_limits<double>::quiet_NaN();
  }
  return true;
}

}  // namespace bluenoise::detail
