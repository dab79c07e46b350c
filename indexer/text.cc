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

}  // namespace s2m::indexer
