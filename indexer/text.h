#pragma once
// Shared tokenising for the text readers: whole-file loading, a line cursor that
// tolerates CRLF/LF mixes, trailing blanks and a missing final newline, and number
// parsing that reports file and line.

#include <charconv>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "core/error.h"

namespace s2m::indexer {

// The whole file as bytes. Throws InputError when it cannot be read.
std::string read_file(const std::filesystem::path& path);
// The same into `into`, whose memory is reused: a reader of many large files keeps one
// buffer instead of mapping fresh, zeroed pages for each (README "Scale: indexing speed").
void read_file(const std::filesystem::path& path, std::string& into);

// Walks a text buffer line by line. Lines come back without their "\n" or "\r\n",
// trailing blanks trimmed; line numbers count from 1.
class LineCursor {
 public:
  LineCursor(std::string_view text, std::string file) : text_(text), file_(std::move(file)) {}

  // Next line into `line`; false at the end of the text.
  bool next(std::string_view& line);
  int line_number() const { return line_; }
  const std::string& file() const { return file_; }
  bool at_end() const { return pos_ >= text_.size(); }

  [[noreturn]] void fail(const std::string& message) const { throw core::InputError(file_, line_, message); }

 private:
  std::string_view text_;
  std::string file_;
  size_t pos_ = 0;
  int line_ = 0;
};

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits off the next whitespace-separated token of `rest`; empty when none is left.
inline std::string_view next_token(std::string_view& rest) {
  size_t i = 0;
  while (i < rest.size() && is_blank(rest[i])) ++i;
  size_t j = i;
  while (j < rest.size() && !is_blank(rest[j])) ++j;
  std::string_view tok = rest.substr(i, j - i);
  rest.remove_prefix(j);
  return tok;
}

// Parses a whole token as a number ("-2.4699e-014", "1", ".0083333").
// Returns false when the token is not exactly one number.
inline bool parse_number(std::string_view tok, double& out) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size() && !tok.empty();
}
// The short decimals motion files are made of ("-12.3456", "0.5", "7"): at most 7
// significant digits and at most 10 after the point, so that the digits as an integer
// (below 2^24) and the power of ten are both exact floats and one division rounds
// correctly (Clinger's fast path): the same float std::from_chars gives, bit for bit
// (AsfAmcTest.ShortDecimalsParseAsFromCharsDoes), in a third of its time. False, with
// `out` untouched, for anything else (exponents, long digit strings, stray characters),
// which parse_number hands to std::from_chars.
inline bool parse_short_decimal(std::string_view tok, float& out) {
  static constexpr float kPow10[11] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f, 1e6f, 1e7f, 1e8f, 1e9f, 1e10f};
  const char* p = tok.data();
  const char* const end = p + tok.size();
  const bool negative = p < end && *p == '-';
  if (p < end && (*p == '-' || *p == '+')) ++p;
  uint32_t digits = 0;
  int significant = 0, after_point = 0;
  bool point = false, any = false;
  for (; p < end; ++p) {
    const char c = *p;
    if (c >= '0' && c <= '9') {
      if (significant > 0 || c != '0') ++significant;
      if (significant > 7) return false;
      digits = digits * 10 + static_cast<uint32_t>(c - '0');
      after_point += point;
      any = true;
    } else if (c == '.' && !point) {
      point = true;
    } else {
      return false;
    }
  }
  if (!any || after_point > 10) return false;
  const float v = static_cast<float>(digits) / kPow10[after_point];
  out = negative ? -v : v;
  return true;
}

inline bool parse_number(std::string_view tok, float& out) {
  if (parse_short_decimal(tok, out)) return true;
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size() && !tok.empty();
}
inline bool parse_int(std::string_view tok, long& out) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size() && !tok.empty();
}

// Parses `tok` as a number or fails at the cursor's line naming what was expected.
double expect_number(const LineCursor& cur, std::string_view tok, std::string_view what);

// Lower-cases ASCII.
std::string lower(std::string_view s);

// ASCII case-insensitive equality, without allocating.
bool iequals(std::string_view a, std::string_view b);

// `s` in double quotes, for messages ("found \"x\"").
std::string in_quotes(std::string_view s);

// The text without a leading UTF-8 byte-order mark.
std::string_view strip_bom(std::string_view text);

}  // namespace s2m::indexer
