// SPDX-License-Identifier: MIT
// Internal: whitespace-separated tokens across lines (the ASCII STL reader's scanner).
#pragma once

#include <cstddef>
#include <string_view>

#include "ply_format.h"

namespace bluenoise::detail {

/// Whitespace-separated tokens across lines, counting lines from 1.
class TokenScanner {
 public:
  TokenScanner(std::string_view text, std::size_t first_line) : text_(text), line_(first_line) {}

  bool next(std::string_view& token) {
    skip_space();
    if (pos_ >= text_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space_or_eol(text_[pos_])) ++pos_;
    token = text_.substr(start, pos_ - start);
    return true;
  }

  /// Skips the rest of the current line, including its line end.
  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
    if (pos_ < text_.size()) eat_eol();
  }

  [[nodiscard]] std::size_t line_number() const { return line_; }

 private:
  void eat_eol() {
    if (text_[pos_] == '\r' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '\n') ++pos_;
    ++pos_;
    ++line_;
  }
  void skip_space() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n' || c == '\r') {
        eat_eol();
      } else if (c == ' ' || c == '\t' || c == '\v' || c == '\f') {
        ++pos_;
      } else {
        break;
      }
    }
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_;
};

}  // namespace bluenoise::detail
