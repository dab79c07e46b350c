#include "indexer/text.h"

#include <fstream>

namespace s2m::indexer {

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::InputError(path.string(), "cannot open the file");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw core::InputError(path.string(), "cannot read the file");
  std::string out(static_cast<size_t>(size), '\0');
  in.seekg(0);
  in.read(out.data(), size);
  if (!in) throw core::InputError(path.string(), "cannot read the file");
  return out;
}

std::shared_ptr<const core::MappedFile> map_text(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw core::InputError(path.string(), "cannot open the file");
  if (!std::filesystem::is_regular_file(status))
    throw core::InputError(path.string(), "cannot read the file: not a regular file");
  if (std::filesystem::file_size(path, ec) == 0 && !ec) return nullptr;
  try {
    return core::MappedFile::open(path, "the file");
  } catch (const core::InputError&) {
    return nullptr;  // not mappable here: the caller reads it
  }
}

bool LineCursor::next(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  size_t end = text_.find('\n', pos_);
  if (end == std::string_view::npos) end = text_.size();
  line = text_.substr(pos_, end - pos_);
  pos_ = end + 1;
  ++line_;
  while (!line.empty() && is_blank(line.back())) line.remove_suffix(1);
  return true;
}

double expect_number(const LineCursor& cur, std::string_view tok, std::string_view what) {
  double v;
  if (tok.empty()) cur.fail("expected " + std::string(what) + ", found the end of the line");
  if (!parse_number(tok, v)) cur.fail("expected " + std::string(what) + ", found \"" + std::string(tok) + "\"");
  return v;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

std::string in_quotes(std::string_view s) {
  // Built by appending: `"\"" + std::string(s)` trips GCC 12's false -Wrestrict (bug 105329).
  std::string out;
  out.reserve(s.size() + 2);
  out += '"';
  out += s;
  out += '"';
  return out;
}

std::string_view strip_bom(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  return text;
}

}  // namespace s2m::indexer
