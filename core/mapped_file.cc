#include "core/mapped_file.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>

#include "core/error.h"

namespace s2m::core {

namespace {

// The mappings the SIGBUS handler may repair. A fixed table of atomics, because a signal
// handler may neither lock nor allocate. begin == 0 marks a free slot.
struct Slot {
  std::atomic<uintptr_t> begin{0};
  std::atomic<uintptr_t> end{0};
  std::atomic<bool> damaged{false};
};
constexpr int kSlots = 256;
Slot g_slots[kSlots];
std::mutex g_slots_mutex;  // taken by register/unregister only, never by the handler
struct sigaction g_previous;
std::once_flag g_installed;

void on_sigbus(int sig, siginfo_t* info, void* context) {
  const uintptr_t a = reinterpret_cast<uintptr_t>(info->si_addr);
  for (Slot& s : g_slots) {
    const uintptr_t b = s.begin.load(std::memory_order_acquire);
    const uintptr_t e = s.end.load(std::memory_order_acquire);
    if (b == 0 || a < b || a >= e) continue;
    // Zero pages in place of the file: the faulting read is retried and succeeds.
    void* r = ::mmap(reinterpret_cast<void*>(b), e - b, PROT_READ, MAP_PRIVATE | MAP_ANONYMOUS | MAP_FIXED, -1, 0);
    if (r != MAP_FAILED) {
      s.damaged.store(true, std::memory_order_release);
      return;
    }
  }
  // Not one of ours: what would have happened without us.
  if ((g_previous.sa_flags & SA_SIGINFO) && g_previous.sa_sigaction != nullptr) {
    g_previous.sa_sigaction(sig, info, context);
  } else if (g_previous.sa_handler != SIG_DFL && g_previous.sa_handler != SIG_IGN && g_previous.sa_handler != nullptr) {
    g_previous.sa_handler(sig);
  } else {
    // The default action: the faulting instruction runs again and the signal kills.
    ::signal(SIGBUS, SIG_DFL);
  }
}

void install_handler() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_sigaction = on_sigbus;
  sa.sa_flags = SA_SIGINFO | SA_NODEFER;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGBUS, &sa, &g_previous);
}

int register_range(const char* data, size_t size) {
  std::call_once(g_installed, install_handler);
  std::lock_guard<std::mutex> lock(g_slots_mutex);
  for (int i = 0; i < kSlots; ++i) {
    if (g_slots[i].begin.load() != 0) continue;
    g_slots[i].damaged.store(false);
    g_slots[i].end.store(reinterpret_cast<uintptr_t>(data) + size);
    g_slots[i].begin.store(reinterpret_cast<uintptr_t>(data), std::memory_order_release);
    return i;
  }
  return -1;
}

}  // namespace

std::shared_ptr<const MappedFile> MappedFile::open(const std::filesystem::path& path, std::string_view what) {
  const std::string file = path.string();
  const std::string it(what);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(file, "cannot open " + it + " (does the file exist?): " + std::strerror(errno));
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(file, "cannot open " + it + ": not a regular file");
  }
  if (st.st_size == 0) {
    ::close(fd);
    throw InputError(file, "truncated: the file is empty");
  }
  void* p = ::mmap(nullptr, static_cast<size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
  if (p == MAP_FAILED) {
    const int error = errno;
    ::close(fd);
    throw InputError(file, "cannot map " + it + " into memory: " + std::strerror(error));
  }
  std::shared_ptr<MappedFile> m(new MappedFile());
  m->name_ = file;
  m->fd_ = fd;
  m->data_ = static_cast<const char*>(p);
  m->size_ = static_cast<size_t>(st.st_size);
  m->slot_ = register_range(m->data_, m->size_);
  if (m->slot_ < 0) throw InputError(file, "too many files mapped at once (at most 256)");
  return m;
}

MappedFile::~MappedFile() {
  if (slot_ >= 0) {
    std::lock_guard<std::mutex> lock(g_slots_mutex);
    g_slots[slot_].begin.store(0, std::memory_order_release);
    g_slots[slot_].end.store(0);
  }
  if (data_ != nullptr) ::munmap(const_cast<char*>(data_), size_);
  if (fd_ >= 0) ::close(fd_);
}

bool MappedFile::damaged() const { return slot_ >= 0 && g_slots[slot_].damaged.load(std::memory_order_acquire); }

uint64_t MappedFile::current_size() const {
  struct stat st;
  if (::fstat(fd_, &st) != 0) return 0;
  return static_cast<uint64_t>(st.st_size);
}

}  // namespace s2m::core
