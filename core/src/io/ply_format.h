// SPDX-License-Identifier: MIT
// Internal: the text scanning helpers and the PLY header model, header parser and body scalar
// readers shared by the mesh readers (io/read_*.cpp) and the point-set reader (analysis.cpp).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace bluenoise::detail {

/// A token of an input file as an error message names it. Only the formats' own keywords
/// ('vertex', 'face', 'facet', ...) are quoted; any other token is described by its size ("a
/// 31-byte word"): messages reach result files and logs that the file's reader may not be
/// allowed to see (a hard link to a private file), so they quote nothing of its content. The
/// line number or byte offset beside it locates the token.
[[nodiscard]] std::string show(std::string_view s);

/// Space, tab, vertical tab, form feed, LF or CR (independent of the C locale).
[[nodiscard]] bool is_space_or_eol(char c);

/// Removes and returns the next whitespace-separated token of `rest` (empty at the end).
std::string_view take_token(std::string_view& rest);

/// Splits text into lines, counting them from 1. `AnyEnding`: a line ends at LF, CRLF or a lone
/// CR. `LfOnly`: a line ends at LF, and one CR before it is dropped.
class LineScanner {
 public:
  enum class Endings { AnyEnding, LfOnly };
  explicit LineScanner(std::string_view text, Endings endings = Endings::AnyEnding)
      : text_(text), endings_(endings) {}

  bool next(std::string_view& line);
  /// Next line that holds a token once a '#' comment is cut off.
  bool next_content(std::string_view& line);

  [[nodiscard]] std::size_t line_number() const { return line_; }
  [[nodiscard]] std::size_t position() const { return pos_; }
  [[nodiscard]] std::size_t remaining() const { return text_.size() - pos_; }

 private:
  std::string_view text_;
  Endings endings_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

/// The value of type T stored at `p`, its bytes reversed first when `swap` (the file's byte
/// order differs from the machine's). `p` need not be aligned.
template <typename T>
T load_bytes(const unsigned char* p, bool swap) {
  std::array<unsigned char, sizeof(T)> raw;
  std::memcpy(raw.data(), p, sizeof(T));
  if (swap) std::reverse(raw.begin(), raw.end());
  T value;
  std::memcpy(&value, raw.data(), sizeof(T));
  return value;
}

enum class PlyScalar { Int8, Uint8, Int16, Uint16, Int32, Uint32, Float32, Float64 };

/// The scalar type named `s` ("char"/"int8", ..., "double"/"float64"), if any.
std::optional<PlyScalar> ply_scalar(std::string_view s);

/// Bytes of one binary value of type `t`.
std::size_t ply_scalar_bytes(PlyScalar t);

struct PlyProperty {
  std::string name;
  PlyScalar type = PlyScalar::Float32;  // item type for lists
  bool is_list = false;
  PlyScalar count_type = PlyScalar::Uint8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t line = 0;  ///< header line of the 'element' keyword
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

struct PlyHeader {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;   ///< offset of the first byte after 'end_header'
  std::size_t header_lines = 0;  ///< number of header lines, 'end_header' included
};

/// The two readers accept slightly different headers; these switches keep each one's rules.
struct PlyHeaderRules {
  /// Lines end only at LF (one trailing CR is dropped); otherwise at LF, CRLF or a lone CR.
  bool lf_lines = false;
  /// The first line must be exactly "ply"; otherwise its first token must be.
  bool exact_magic = false;
  /// Element counts are read like `istream >> long long` (a numeric prefix of the token);
  /// otherwise the whole token must be an integer.
  bool count_prefix = false;
  /// A list property needs a name (scalar properties always do).
  bool list_needs_name = true;
};

enum class PlyHeaderIssue {
  NoMagic,                ///< first line is not the 'ply' magic
  NoEndHeader,            ///< the file ends before 'end_header'
  UnknownFormat,          ///< token: the format
  BadElement,             ///< not 'element <name> <count>'
  NegativeCount,          ///< token: the element name
  PropertyBeforeElement,  ///<
  BadListType,            ///< unknown list count or item type
  ListCountNotInteger,    ///< floating-point list count type
  UnknownPropertyType,    ///< token: the type
  PropertyWithoutName,    ///<
  UnknownKeyword,         ///< token: the keyword
  NoFormat,               ///< no 'format' line
};

struct PlyHeaderError {
  PlyHeaderIssue issue = PlyHeaderIssue::NoMagic;
  std::size_t line = 0;  ///< 1-based header line (0 when not tied to a line)
  std::string text;      ///< that line
  std::string token;     ///< see PlyHeaderIssue
};

/// Parses the header at the start of `text`. On failure returns false and fills `error`.
bool parse_ply_header(std::string_view text, const PlyHeaderRules& rules, PlyHeader& header,
                      PlyHeaderError& error);

/// Reads binary PLY values; every read is bounds-checked.
class PlyBinaryReader {
 public:
  PlyBinaryReader(std::string_view data, bool big_endian);

  /// False when the data ends first.
  bool read(PlyScalar t, double& out);
  /// False (and nothing skipped) when fewer than `bytes` remain.
  bool skip(std::uint64_t bytes);
  [[nodiscard]] std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  const unsigned char* p_;
  const unsigned char* end_;
  bool swap_;
};

/// Reads ASCII PLY values as whitespace-separated tokens, counting lines.
class PlyAsciiReader {
 public:
  PlyAsciiReader(std::string_view data, std::size_t first_line) : data_(data), line_(first_line) {}

  /// False at the end of the data. When the token is not a number, `bad` receives it (else it
  /// is left empty) and `out` is NaN. A leading '+' is accepted.
  bool read(double& out, std::string_view& bad);
  [[nodiscard]] std::size_t size() const { return data_.size(); }
  [[nodiscard]] std::size_t line() const { return line_; }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
  std::size_t line_;
};

}  // namespace bluenoise::detail
