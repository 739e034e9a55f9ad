#include "lbmlsm/common/shared_segment.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <sstream>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

namespace {

constexpr char kMagic[8] = {'L', 'B', 'M', 'L', 'S', 'M', 'S', 'A'};
constexpr std::size_t kPage = 4096;
constexpr std::size_t kAlign = 64;  // each array starts on a cache line

std::size_t round_up(std::size_t bytes, std::size_t to) { return (bytes + to - 1) / to * to; }

std::string path_of(const std::string& directory, const std::string& name) {
  return directory.empty() ? name : directory + "/" + name;
}

std::uint64_t load_u64(const char* p) {
  std::uint64_t v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

void store_u64(char* p, std::uint64_t v) { std::memcpy(p, &v, sizeof v); }

/// ZeroMQ's deallocator of a frame in a segment: drops the frame's reference to the mapping.
void release_segment(void*, void* hint) { delete static_cast<std::shared_ptr<SharedSegment>*>(hint); }

}  // namespace

std::shared_ptr<SharedSegment> SharedSegment::create(const std::string& directory, const std::string& name,
                                                     std::uint64_t generation, std::size_t bank_bytes) {
  LBMLSM_ASSERT(bank_bytes % kPage == 0 && bank_bytes > kBankHeaderBytes);
  const std::string path = path_of(directory, name);
  // O_EXCL | O_NOFOLLOW: never an existing file, never through a symbolic link.
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  LBMLSM_CHECK(fd >= 0, "cannot create the shared memory segment " << path << ": " << std::strerror(errno));
  std::shared_ptr<SharedSegment> segment(new SharedSegment());
  segment->directory_ = directory;
  segment->name_ = name;
  segment->generation_ = generation;
  segment->bank_bytes_ = bank_bytes;
  segment->size_ = kHeaderBytes + kBanks * bank_bytes;
  segment->writable_ = true;
  segment->linked_ = true;
  // Allocated now, so that a full file system is an error here rather than a SIGBUS later.
  const int allocated = ::posix_fallocate(fd, 0, static_cast<off_t>(segment->size_));
  void* base = allocated == 0 ? ::mmap(nullptr, segment->size_, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0)
                              : MAP_FAILED;
  const int error = allocated != 0 ? allocated : errno;
  ::close(fd);
  if (base == MAP_FAILED) {
    ::unlink(path.c_str());
    LBMLSM_CHECK(false, "cannot allocate and map the shared memory segment " << path << " ("
                                                                             << segment->size_ << " bytes): "
                                                                             << std::strerror(error));
  }
  segment->base_ = static_cast<char*>(base);
  std::memcpy(segment->base_, kMagic, sizeof kMagic);
  store_u64(segment->base_ + 8, generation);
  store_u64(segment->base_ + 16, segment->size_);
  store_u64(segment->base_ + 24, bank_bytes);
  store_u64(segment->base_ + 32, kBanks);
  return segment;
}

std::shared_ptr<SharedSegment> SharedSegment::open(const std::string& directory, const std::string& name,
                                                   const std::string& context) {
  const std::string path = path_of(directory, name);
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  LBMLSM_CHECK(fd >= 0, context << " names segment " << path << ", which cannot be opened: " << std::strerror(errno));
  struct stat st {};
  const bool private_file = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_uid == ::geteuid() &&
                            (st.st_mode & 077) == 0;
  if (!private_file) {
    ::close(fd);
    LBMLSM_CHECK(false, context << " names " << path << ", which is not a regular file of this user "
                                << "with mode 0600 (mode " << std::oct << (st.st_mode & 07777) << ")");
  }
  const auto size = static_cast<std::size_t>(st.st_size);
  void* base = size >= kHeaderBytes ? ::mmap(nullptr, size, PROT_READ, MAP_SHARED, fd, 0) : MAP_FAILED;
  ::close(fd);
  LBMLSM_CHECK(base != MAP_FAILED, context << " names " << path << " (" << size
                                           << " bytes), which is not a shared memory segment");
  std::shared_ptr<SharedSegment> segment(new SharedSegment());
  segment->base_ = static_cast<char*>(base);
  segment->size_ = size;
  segment->directory_ = directory;
  segment->name_ = name;
  const char* h = segment->base_;
  segment->generation_ = load_u64(h + 8);
  segment->bank_bytes_ = load_u64(h + 24);
  // The header must describe this very file: a reader never indexes beyond the mapping.
  LBMLSM_CHECK(std::memcmp(h, kMagic, sizeof kMagic) == 0 && load_u64(h + 16) == size &&
                   load_u64(h + 32) == kBanks && segment->bank_bytes_ > kBankHeaderBytes &&
                   segment->bank_bytes_ % 8 == 0 && segment->bank_bytes_ <= (size - kHeaderBytes) / kBanks,
               context << " names " << path << " (" << size
                       << " bytes), whose header is not that of a lbmlsm shared memory segment");
  return segment;
}

SharedSegment::~SharedSegment() {
  if (base_ != nullptr) ::munmap(base_, size_);
}

long SharedSegment::bank_of(std::uint64_t offset, std::uint64_t length) const {
  if (offset < kHeaderBytes) return -1;
  const std::uint64_t k = (offset - kHeaderBytes) / bank_bytes_;
  if (k >= kBanks) return -1;
  const std::uint64_t start = bank_offset(k), end = start + bank_bytes_;
  if (offset < start + kBankHeaderBytes || length > end - offset) return -1;
  return static_cast<long>(k);
}

std::uint64_t SharedSegment::sequence(std::size_t k) const {
  return std::atomic_ref<std::uint64_t>(*reinterpret_cast<std::uint64_t*>(base_ + bank_offset(k)))
      .load(std::memory_order_acquire);
}

void SharedSegment::set_sequence(std::size_t k, std::uint64_t sequence) {
  LBMLSM_ASSERT(writable_);
  std::atomic_ref<std::uint64_t>(*reinterpret_cast<std::uint64_t*>(base_ + bank_offset(k)))
      .store(sequence, std::memory_order_release);
}

void SharedSegment::unlink() {
  if (!linked_) return;
  ::unlink(path_of(directory_, name_).c_str());
  linked_ = false;
}

ArrayFrame shared_array_frame(const std::shared_ptr<SharedSegment>& segment, std::size_t offset,
                              std::size_t values, std::uint64_t sequence) {
  ArrayFrame frame;
  if (values == 0) return frame;
  // The ZeroMQ message holds a reference of its own: a frame handed to ZeroMQ (sent as a raw
  // frame to a peer without shared arrays) keeps the mapping until the I/O thread is done.
  frame.message_ = zmq::message_t(segment->base() + offset, values * sizeof(double), release_segment,
                                  new std::shared_ptr<SharedSegment>(segment));
  frame.segment_ = segment;
  frame.segment_offset_ = offset;
  frame.sequence_ = sequence;
  return frame;
}

SharedArrayWriter::SharedArrayWriter(std::string directory, std::string prefix)
    : directory_(std::move(directory)), prefix_(std::move(prefix)) {}

SharedArrayWriter::~SharedArrayWriter() {
  for (auto& s : linked_) s->unlink();
}

void SharedArrayWriter::grow(std::size_t needed_bytes) {
  // A message's arrays stay in one bank: a new, larger segment (the next generation) when they
  // do not fit. Twice what is needed, so that the usual message (several arrays allocated one
  // by one) fits from its first array on.
  const std::size_t old = segment_ ? segment_->bank_bytes() : 0;
  const std::size_t bank = round_up(std::max({2 * old, 2 * needed_bytes + kAlign, std::size_t{1} << 20}), kPage);
  generation_ += 1;
  segment_ = SharedSegment::create(directory_, prefix_ + ".g" + std::to_string(generation_) + ".shm", generation_,
                                   bank);
  linked_.push_back(segment_);
  fill_ = SharedSegment::kBankHeaderBytes;
}

ArrayFrame SharedArrayWriter::allocate(std::size_t values) {
  if (values == 0) return ArrayFrame();
  const std::size_t bytes = values * sizeof(double);
  if (!segment_ || fill_ + bytes > segment_->bank_bytes()) {
    // Arrays already placed in the old segment's bank stay valid where they are.
    grow(bytes);
  }
  const std::size_t offset = segment_->bank_offset(bank_) + fill_;
  fill_ = round_up(fill_ + bytes, kAlign);
  return shared_array_frame(segment_, offset, values, 0);
}

void SharedArrayWriter::reserve(std::size_t values, std::size_t arrays) {
  if (values == 0 || arrays == 0) return;
  const std::size_t bytes = values * sizeof(double);
  if (!segment_) grow(bytes);  // the segment the first allocate() would make
  // The message as allocate() lays it out: each array from a cache line.
  const std::size_t message = arrays * round_up(bytes, kAlign);
  if (SharedSegment::kBankHeaderBytes + message > segment_->bank_bytes()) grow(message);
  for (std::size_t k = 0; k < SharedSegment::kBanks; ++k)
    std::memset(segment_->base() + segment_->bank_offset(k) + SharedSegment::kBankHeaderBytes, 0, message);
}

std::vector<proto::SharedArray> SharedArrayWriter::place_message(std::vector<ArrayFrame>& frames) {
  const std::uint64_t sequence = sequence_ + 1;
  std::vector<proto::SharedArray> out;
  std::vector<std::shared_ptr<SharedSegment>> stamped;
  for (ArrayFrame& frame : frames) {
    proto::SharedArray d;
    if (frame.empty()) {  // no segment: 0 bytes
      out.push_back(d);
      continue;
    }
    const auto& s = frame.segment();
    const std::uint64_t bytes = frame.size() * sizeof(double);
    bool described = false;
    if (s && s->directory() == directory_) {
      const long bank = s->bank_of(frame.segment_offset(), bytes);
      if (s->writable() && frame.sequence() == 0 && s == segment_ && bank == static_cast<long>(bank_)) {
        described = true;  // allocated here for this message: stamp it below
        d.set_sequence(sequence);
      } else if (!s->writable() && bank >= 0) {
        // A peer's array, forwarded within its validity (checked: the writer has not moved on).
        LBMLSM_CHECK(s->sequence(static_cast<std::size_t>(bank)) == frame.sequence(),
                     "internal error: a shared array of " << s->name() << " (sequence " << frame.sequence()
                                                          << ") was kept past its writer's next message");
        described = true;
        d.set_sequence(frame.sequence());
      }
    }
    if (!described) {
      // Another segment's or a plain frame: copied into this writer's bank.
      ArrayFrame copy = allocate(frame.size());
      std::memcpy(copy.data(), frame.data(), bytes);
      frame = std::move(copy);
      d.set_sequence(sequence);
    }
    d.set_segment(frame.segment()->name());
    d.set_generation(frame.segment()->generation());
    d.set_offset(frame.segment_offset());
    d.set_length(bytes);
    // This writer's own bank (allocated or copied): stamped below. A peer's is read-only.
    if (frame.segment()->writable() && std::find(stamped.begin(), stamped.end(), frame.segment()) == stamped.end())
      stamped.push_back(frame.segment());
    out.push_back(d);
  }
  // The data is complete: the bank's sequence word says so (release), then the message is sent.
  for (auto& s : stamped) s->set_sequence(bank_, sequence);
  sequence_ = sequence;
  bank_ = (bank_ + 1) % SharedSegment::kBanks;
  fill_ = SharedSegment::kBankHeaderBytes;
  sent_since_answer_ = true;
  return out;
}

void SharedArrayWriter::peer_answered() {
  if (!sent_since_answer_) return;
  sent_since_answer_ = false;
  // Every segment that carried a message has now been mapped by its readers; the current
  // segment stays linked only while it has carried nothing yet.
  std::vector<std::shared_ptr<SharedSegment>> keep;
  for (auto& s : linked_) {
    const bool used = s->sequence(0) != 0 || s->sequence(1) != 0;
    if (used) {
      s->unlink();
    } else {
      keep.push_back(s);
    }
  }
  linked_ = std::move(keep);
}

ArrayFrame SharedArrayReader::resolve(const proto::SharedArray& d, std::int64_t declared, const std::string& context) {
  LBMLSM_CHECK(declared >= 0 && d.length() == static_cast<std::uint64_t>(declared) * sizeof(double),
               context << " has length " << d.length() << " bytes, but the header declares " << declared
                       << " values (" << declared * 8 << " bytes)");
  if (declared == 0) {
    LBMLSM_CHECK(d.segment().empty() && d.offset() == 0,
                 context << " is empty but names segment '" << d.segment() << "' at offset " << d.offset());
    return ArrayFrame();
  }
  const std::string& name = d.segment();
  LBMLSM_CHECK(!name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
                   name.find('\0') == std::string::npos,
               context << " names segment '" << name << "', which is not a file name in the run directory");
  auto it = mapped_.find(name);
  if (it == mapped_.end()) it = mapped_.emplace(name, SharedSegment::open(directory_, name, context)).first;
  const std::shared_ptr<SharedSegment>& s = it->second;
  LBMLSM_CHECK(d.generation() == s->generation(), context << " names generation " << d.generation()
                                                          << " of segment " << name << ", which holds generation "
                                                          << s->generation());
  const long bank = d.offset() % sizeof(double) == 0 ? s->bank_of(d.offset(), d.length()) : -1;
  LBMLSM_CHECK(bank >= 0, context << " at offset " << d.offset() << " with length " << d.length()
                                  << " is not inside one bank's data of segment " << name << " ("
                                  << SharedSegment::kBanks << " banks of " << s->bank_bytes() << " bytes from offset "
                                  << SharedSegment::kHeaderBytes << ", data from byte "
                                  << SharedSegment::kBankHeaderBytes << " of a bank, 8-aligned)");
  const std::uint64_t held = s->sequence(static_cast<std::size_t>(bank));
  LBMLSM_CHECK(held == d.sequence(), context << " has sequence " << d.sequence() << ", but bank " << bank
                                             << " of segment " << name << " holds sequence " << held
                                             << " (overwritten, or not written yet)");
  return shared_array_frame(s, static_cast<std::size_t>(d.offset()), static_cast<std::size_t>(declared), d.sequence());
}

std::string ipc_directory(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) != 0) return "";
  const std::string path = endpoint.substr(6);
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

bool shared_arrays_possible(const std::string& endpoint, std::string* why) {
  const auto no = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (endpoint.rfind("ipc://", 0) != 0) return no("not an ipc endpoint");
  const std::string directory = ipc_directory(endpoint);
  struct stat st {};
  if (::lstat(directory.c_str(), &st) != 0) return no("cannot stat " + directory + ": " + std::strerror(errno));
  if (!S_ISDIR(st.st_mode) || st.st_uid != ::geteuid() || (st.st_mode & 077) != 0)
    return no(directory + " is not a private (0700) directory of this user");
  return true;
}

bool offer_shared_arrays(const proto::Hello& hello, const std::string& endpoint) {
  const auto& c = hello.capabilities();
  const auto lists = [&](const char* name) { return std::find(c.begin(), c.end(), name) != c.end(); };
  return lists("raw_arrays") && lists("shared_arrays") && shared_arrays_possible(endpoint);
}

}  // namespace lbmlsm
