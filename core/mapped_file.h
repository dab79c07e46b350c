#pragma once
// A file mapped read-only into memory, for the database reader's zero-copy views.
//
// The mapping is private (MAP_PRIVATE) and read-only. Reading a page of a mapping past
// the end of its file raises SIGBUS, which would kill the program when another program
// truncates the file while we hold it (`sketch2mocap index` never does: it writes a new
// file and renames it, and the old one stays intact while mapped). So every mapping is
// registered with one SIGBUS handler: a fault inside a registered mapping replaces the
// whole mapping by zero pages and marks it damaged, and the read goes on; whoever checks
// the mapping afterwards (a section's checksum, `damaged()`) reports the file as changed.
// A fault anywhere else is passed to the handler that was there before (or the default).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace s2m::core {

class MappedFile {
 public:
  // Maps the whole file. Throws InputError naming the file when it cannot be opened or
  // mapped, or is empty; `what` names the file in those messages ("the database").
  static std::shared_ptr<const MappedFile> open(const std::filesystem::path& path,
                                                std::string_view what = "the database");
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::span<const char> bytes() const { return {data_, size_}; }
  const std::string& name() const { return name_; }
  // True once a read past the file's end was answered with zeros (the file was truncated
  // while mapped): what was read from the mapping since is not the file.
  bool damaged() const;
  // The file's size now (fstat of the descriptor we hold); it shrinks when the file is
  // truncated in place.
  uint64_t current_size() const;

 private:
  MappedFile() = default;
  std::string name_;
  int fd_ = -1;
  const char* data_ = nullptr;
  size_t size_ = 0;
  int slot_ = -1;  // index in the SIGBUS handler's table, -1 when not registered
};

}  // namespace s2m::core
