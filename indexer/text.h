#pragma once
// Shared tokenising for the text readers: whole-file loading and mapping, a line cursor that
// tolerates CRLF/LF mixes, trailing blanks and a missing final newline, and number
// parsing that reports file and line.

#include <charconv>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "core/error.h"
#include "core/mapped_file.h"

namespace s2m::indexer {

// The whole file as bytes. Throws InputError when it cannot be read.
std::string read_file(const std::filesystem::path& path);

// The file memory-mapped (core/mapped_file.h), or null when it is empty or cannot be
// mapped (a file system without mmap): read_file it then. Throws InputError naming the
// file when it does not exist or is not a regular file.
std::shared_ptr<const core::MappedFile> map_text(const std::filesystem::path& path);

// parse(text) on the file's bytes, mapped rather than copied: the indexer reads over
// 100 MB of AMC text, and the kernel's copy of it into strings was 7.5% of `index`'s
// samples (docs/speed-and-scale.md). An empty file parses
// as "", and a file that cannot be mapped is read as before. A file truncated while it is
// parsed reads as zeros past its new end instead of crashing (core/mapped_file.h);
// whatever the parser made of that, the result is an InputError that says the file
// changed.
template <typename Parse>
auto parse_file(const std::filesystem::path& path, Parse&& parse) {
  const std::shared_ptr<const core::MappedFile> map = map_text(path);
  if (!map) {
    const std::string text = read_file(path);
    return parse(std::string_view(text));
  }
  const auto changed = [&] {
    return core::InputError(path.string(), "the file changed (was truncated) while it was read");
  };
  try {
    auto out = parse(std::string_view(map->bytes().data(), map->bytes().size()));
    if (map->damaged()) throw changed();
    return out;
  } catch (const core::InputError&) {
    if (map->damaged()) throw changed();
    throw;
  }
}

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
// A decimal written as [-]digits[.digits] whose digits, the point removed, make an
// integer m of at most 2^24 with at most 10 of them after the point: m and 10^k are
// exact floats, so the one IEEE division m / 10^k is the correctly rounded value, the
// float std::from_chars gives (Clinger's fast path; `ParseNumberTest` compares the two on
// a million decimals). Mocap files write nearly every value this way ("-12.3456"); with
// it, one-thread `index` of the CMU sample takes 866 ms of CPU instead of 1,056. False
// (out untouched) for anything else.
inline bool parse_short_decimal(std::string_view tok, float& out) {
  static constexpr float kPow10[] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f, 1e6f, 1e7f, 1e8f, 1e9f, 1e10f};
  const char* p = tok.data();
  const char* const end = p + tok.size();
  const bool negative = p != end && *p == '-';
  p += negative;
  uint64_t m = 0;
  int digits = 0, after_point = -1;  // -1: no point yet
  for (; p != end; ++p) {
    const unsigned d = static_cast<unsigned char>(*p) - '0';
    if (d <= 9) {
      if (++digits > 17) return false;
      m = m * 10 + d;
      after_point += after_point >= 0;
    } else if (*p == '.' && after_point < 0 && digits > 0) {
      after_point = 0;
    } else {
      return false;
    }
  }
  if (digits == 0 || after_point == 0 || m > (uint64_t{1} << 24) || after_point > 10) return false;
  const float v = static_cast<float>(m) / kPow10[after_point < 0 ? 0 : after_point];
  out = negative ? -v : v;
  return true;
}

inline bool parse_number(std::string_view tok, float& out) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  if (parse_short_decimal(tok, out)) return true;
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
