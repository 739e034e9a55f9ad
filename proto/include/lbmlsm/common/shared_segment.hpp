#pragma once
/// @file shared_segment.hpp
/// Shared-memory array transport of an ipc run (docs/protocol.md, "Shared-memory arrays").
///
/// A writer (each participant, and the coupler for arrays it makes itself) owns a segment: a
/// file in the run's private ipc directory, created O_CREAT | O_EXCL | O_NOFOLLOW with mode 0600
/// and mapped by every process that reads it. The step messages then carry only the protobuf
/// header with one proto::SharedArray (segment, generation, offset, length, sequence) per array;
/// the bytes stay where the writer put them, so the coupler checks, records and forwards them
/// without a copy, and the receiver reads them in place.
///
/// Layout of a segment file (little-endian, offsets in bytes):
///   [0, 4096)                  header: "LBMLSMSA", generation, file size, bank bytes, bank count
///   4096 + k × bank_bytes      bank k (k = 0, 1): its sequence word (8 bytes, at the bank's
///                              start), then the arrays of one message from byte 64 on
/// Two banks: message m of a writer uses bank m mod 2, so a writer never overwrites the data of
/// its previous message, which a peer may still read (the lockstep order of Fig. 2 guarantees
/// that a reader is done with message m − 1 before the writer is asked for message m + 1). The
/// sequence word holds m while bank m mod 2 carries message m; a reader refuses a descriptor
/// whose sequence differs from it (the data was overwritten, or never written).
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/common/coupling_message.hpp"
#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm {

/// One mapped segment file (a writer's read-write mapping, or a reader's read-only one). The
/// mapping lives as long as the last ArrayFrame that points into it.
class SharedSegment {
 public:
  static constexpr std::size_t kHeaderBytes = 4096;
  static constexpr std::size_t kBankHeaderBytes = 64;
  static constexpr std::size_t kBanks = 2;

  /// Creates `directory`/`name` (O_CREAT | O_EXCL | O_NOFOLLOW, mode 0600) with kBanks banks of
  /// `bank_bytes` (a multiple of 4096), allocates its space and maps it read-write.
  static std::shared_ptr<SharedSegment> create(const std::string& directory, const std::string& name,
                                               std::uint64_t generation, std::size_t bank_bytes);
  /// Maps `directory`/`name` read-only: it must be a regular file of this user that group and
  /// others cannot access, with a segment header. `context` starts the error message
  /// ("malformed message from fluid_solver: shared array fluid_forces.forces").
  static std::shared_ptr<SharedSegment> open(const std::string& directory, const std::string& name,
                                             const std::string& context);
  ~SharedSegment();
  SharedSegment(const SharedSegment&) = delete;
  SharedSegment& operator=(const SharedSegment&) = delete;

  const std::string& name() const { return name_; }
  const std::string& directory() const { return directory_; }
  std::uint64_t generation() const { return generation_; }
  std::size_t size() const { return size_; }
  std::size_t bank_bytes() const { return bank_bytes_; }
  bool writable() const { return writable_; }
  char* base() const { return base_; }

  /// Start offset of bank k.
  std::size_t bank_offset(std::size_t k) const { return kHeaderBytes + k * bank_bytes_; }
  /// The bank whose data area holds [offset, offset + length), or −1.
  long bank_of(std::uint64_t offset, std::uint64_t length) const;
  /// The sequence word of bank k (acquire) and, for the writer, its store (release).
  std::uint64_t sequence(std::size_t k) const;
  void set_sequence(std::size_t k, std::uint64_t sequence);

  /// Writer: removes the file's name (idempotent); the mapping stays valid.
  void unlink();
  bool linked() const { return linked_; }

 private:
  SharedSegment() = default;
  std::string directory_;
  std::string name_;
  std::uint64_t generation_ = 0;
  std::size_t size_ = 0;
  std::size_t bank_bytes_ = 0;
  char* base_ = nullptr;
  bool writable_ = false;
  bool linked_ = false;
};

/// An ArrayFrame pointing into `segment` at `offset` (`values` doubles), received as message
/// `sequence` of its writer (0: a writer's frame not yet sent).
ArrayFrame shared_array_frame(const std::shared_ptr<SharedSegment>& segment, std::size_t offset,
                              std::size_t values, std::uint64_t sequence);

/// The writer side of one channel: its segment (replaced by a larger one of the next
/// generation when a message does not fit), the bank of the next message, and the unlinking of
/// segment files once every reader has mapped them.
class SharedArrayWriter {
 public:
  /// Segments are `directory`/`prefix`.gGENERATION.shm.
  SharedArrayWriter(std::string directory, std::string prefix);
  ~SharedArrayWriter();  // removes the files still linked
  SharedArrayWriter(const SharedArrayWriter&) = delete;
  SharedArrayWriter& operator=(const SharedArrayWriter&) = delete;

  /// `values` uninitialised doubles in the bank of the next message (a participant fills its
  /// reply there directly: no copy at sending).
  ArrayFrame allocate(std::size_t values);

  /// Set-up: makes the segment the step messages of `arrays` arrays of `values` doubles each
  /// will use (the one their first allocate() would create) and writes both banks' data area
  /// once, so that the first touch of its pages is paid before the first step rather than in
  /// steps 1 and 2 (on this project's VM ≈ 24 ms per 10 MB written, docs/performance.md,
  /// "Exchange and waiting"). The sequence words stay 0: no reader takes the zeros for a message.
  void reserve(std::size_t values, std::size_t arrays);

  /// Sending one message: the descriptor of each array (`frames` whose data is already in a
  /// segment the peer can map, in `directory`, are described as they are; the others are
  /// copied into this writer's bank first), then the bank's sequence word is stamped and the
  /// next message will use the other bank.
  std::vector<proto::SharedArray> place_message(std::vector<ArrayFrame>& frames);

  /// The peer answered (any message received after a send): every segment used so far has been
  /// mapped by all its readers (the coupler maps on receipt, and forwards within the step it
  /// received), so the files are unlinked; nothing is left behind however the processes end.
  void peer_answered();

  const std::string& directory() const { return directory_; }

 private:
  void grow(std::size_t needed_bytes);
  std::string directory_;
  std::string prefix_;
  std::shared_ptr<SharedSegment> segment_;
  std::vector<std::shared_ptr<SharedSegment>> linked_;  // files not unlinked yet
  std::uint64_t generation_ = 0;
  std::uint64_t sequence_ = 0;   // of the last message sent
  std::size_t bank_ = 1;         // bank of the next message: message m uses bank m mod 2
  std::size_t fill_ = 0;         // bytes used in that bank (from its start)
  bool sent_since_answer_ = false;
};

/// The reader side of one channel: the segments mapped so far, by name.
class SharedArrayReader {
 public:
  explicit SharedArrayReader(std::string directory) : directory_(std::move(directory)) {}

  /// The array `descriptor` describes, `declared` doubles (the header's count), checked: a file
  /// name (no '/'), the generation the file holds, offset and length inside one bank's data,
  /// 8-aligned, length = 8 × declared, and the bank's sequence word equal to the descriptor's.
  /// `context` names sender and field for the message ("malformed message from NAME: shared
  /// array fluid_step.positions").
  ArrayFrame resolve(const proto::SharedArray& descriptor, std::int64_t declared, const std::string& context);

  const std::string& directory() const { return directory_; }

 private:
  std::string directory_;
  std::map<std::string, std::shared_ptr<SharedSegment>> mapped_;
};

/// The directory of an ipc:// endpoint's socket file ("" for another transport).
std::string ipc_directory(const std::string& endpoint);

/// Whether shared-memory arrays may be used on `endpoint`: an ipc endpoint whose directory is
/// this user's and inaccessible to group and others. Otherwise `why` says why not.
bool shared_arrays_possible(const std::string& endpoint, std::string* why = nullptr);

/// The coupler's answer to `hello` on `endpoint` (Welcome.shared_arrays): the participant lists
/// "raw_arrays" and "shared_arrays", and shared_arrays_possible(endpoint).
bool offer_shared_arrays(const proto::Hello& hello, const std::string& endpoint);

}  // namespace lbmlsm
