// Shared-memory arrays (shared_segment.hpp, docs/protocol.md "Shared-memory arrays"): a writer
// and a reader in one process on a private directory. Double buffering (message m in bank
// m mod 2, the previous message's bytes untouched), the sequence check that catches a kept
// frame, the next generation when a message outgrows the bank, the set-up's reserve, unlinking
// once the peer answered, and when shared arrays are allowed at all.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/shared_segment.hpp"

using namespace lbmlsm;

namespace {

struct PrivateDirectory {
  std::string path;
  PrivateDirectory() {
    char templ[] = "/tmp/lbmlsm-shm-test-XXXXXX";
    path = ::mkdtemp(templ);  // mode 0700
  }
  ~PrivateDirectory() { std::filesystem::remove_all(path); }
};

/// A message of arrays filled with `base + i`, placed by `writer`.
std::vector<proto::SharedArray> send(SharedArrayWriter& writer, std::vector<std::size_t> sizes, double base) {
  std::vector<ArrayFrame> frames;
  for (std::size_t n : sizes) {
    frames.push_back(writer.allocate(n));
    for (std::size_t i = 0; i < n; ++i) frames.back().data()[i] = base + static_cast<double>(i);
  }
  return writer.place_message(frames);
}

std::string error_of(SharedArrayReader& reader, const proto::SharedArray& d, std::int64_t declared) {
  try {
    reader.resolve(d, declared, "ctx");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SharedArrays, DoubleBufferedBanksKeepThePreviousMessage) {
  PrivateDirectory dir;
  SharedArrayWriter writer(dir.path, "w");
  SharedArrayReader reader(dir.path);
  const auto m1 = send(writer, {300, 300}, 1000.0);
  const auto m2 = send(writer, {300, 300}, 2000.0);
  ASSERT_EQ(m1.size(), 2u);
  EXPECT_EQ(m1[0].sequence(), 1u);
  EXPECT_EQ(m2[0].sequence(), 2u);
  EXPECT_EQ(m1[0].segment(), "w.g1.shm");
  EXPECT_NE(m1[0].offset(), m2[0].offset());  // other bank
  // Message 1 is intact after message 2 was written: the reader may still be on it.
  ArrayFrame a = reader.resolve(m1[1], 300, "ctx");
  const ArrayFrame b = reader.resolve(m2[1], 300, "ctx");
  for (std::size_t i = 0; i < 300; ++i) {
    ASSERT_EQ(a.data()[i], 1000.0 + static_cast<double>(i));
    ASSERT_EQ(b.data()[i], 2000.0 + static_cast<double>(i));
  }
  // Message 3 reuses message 1's bank: its descriptor is then refused, not read as garbage.
  const auto m3 = send(writer, {300, 300}, 3000.0);
  EXPECT_EQ(m3[0].offset(), m1[0].offset());
  EXPECT_EQ(error_of(reader, m1[0], 300),
            "ctx has sequence 1, but bank 1 of segment w.g1.shm holds sequence 3 (overwritten, or not written yet)");
  // A reader-side frame of message 1, forwarded now through another writer, is caught too.
  SharedArrayWriter forwarder(dir.path, "f");
  std::vector<ArrayFrame> kept;
  kept.push_back(std::move(a));
  try {
    forwarder.place_message(kept);
    FAIL() << "a kept frame was forwarded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("was kept past its writer's next message"), std::string::npos) << e.what();
  }
}

TEST(SharedArrays, ALargerMessageGoesToTheNextGeneration) {
  PrivateDirectory dir;
  SharedArrayWriter writer(dir.path, "w");
  SharedArrayReader reader(dir.path);
  const auto small = send(writer, {1000}, 0.0);
  const auto large = send(writer, {1000000}, 5.0);  // 8 MB: more than the first bank (1 MB)
  EXPECT_EQ(small[0].generation(), 1u);
  EXPECT_EQ(large[0].generation(), 2u);
  EXPECT_EQ(large[0].segment(), "w.g2.shm");
  const ArrayFrame f = reader.resolve(large[0], 1000000, "ctx");
  EXPECT_EQ(f.data()[999999], 5.0 + 999999.0);
  proto::SharedArray wrong = large[0];
  wrong.set_generation(1);
  EXPECT_EQ(error_of(reader, wrong, 1000000), "ctx names generation 1 of segment w.g2.shm, which holds generation 2");
}

// reserve() (set-up): the segment the first message would have made, already touched; the
// messages then land in it unchanged (same generation, same offsets as without the reserve),
// and the zeros it wrote are never a message (sequence 0 in both banks).
TEST(SharedArrays, ReserveMakesTheFirstMessagesSegmentAhead) {
  PrivateDirectory dir;
  SharedArrayWriter plain(dir.path, "p"), reserved(dir.path, "r");
  reserved.reserve(300000, 2);
  ASSERT_TRUE(std::filesystem::exists(dir.path + "/r.g1.shm"));
  SharedArrayReader reader(dir.path);
  proto::SharedArray unsent;
  unsent.set_segment("r.g1.shm");
  unsent.set_generation(1);
  unsent.set_offset(SharedSegment::kHeaderBytes + SharedSegment::kBankHeaderBytes);
  unsent.set_length(8 * 300000);
  unsent.set_sequence(1);
  EXPECT_NE(error_of(reader, unsent, 300000).find("holds sequence 0"), std::string::npos);
  for (int m = 1; m <= 3; ++m) {
    const auto a = send(plain, {300000, 300000}, 10.0 * m);
    const auto b = send(reserved, {300000, 300000}, 10.0 * m);
    for (std::size_t k = 0; k < 2; ++k) {
      EXPECT_EQ(a[k].generation(), 1u);
      EXPECT_EQ(b[k].generation(), 1u);  // no regrowth after the reserve
      EXPECT_EQ(a[k].offset(), b[k].offset());
      EXPECT_EQ(b[k].sequence(), static_cast<std::uint64_t>(m));
      const ArrayFrame f = reader.resolve(b[k], 300000, "ctx");
      EXPECT_EQ(f.data()[299999], 10.0 * m + 299999.0);
    }
  }
  reserved.reserve(0, 2);  // nothing to reserve: no new segment
  EXPECT_FALSE(std::filesystem::exists(dir.path + "/r.g2.shm"));
}

TEST(SharedArrays, FilesArePrivateAndUnlinkedOnceThePeerAnswered) {
  PrivateDirectory dir;
  SharedArrayReader reader(dir.path);
  proto::SharedArray d;
  {
    SharedArrayWriter writer(dir.path, "w");
    d = send(writer, {64}, 1.0)[0];
    struct stat st {};
    ASSERT_EQ(::stat((dir.path + "/w.g1.shm").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    const ArrayFrame mapped = reader.resolve(d, 64, "ctx");  // the reader maps on receipt
    writer.peer_answered();
    EXPECT_FALSE(std::filesystem::exists(dir.path + "/w.g1.shm"));
    EXPECT_EQ(mapped.data()[63], 64.0);  // the mapping outlives the name
    (void)send(writer, {64}, 2.0);       // the next message: same (unlinked) segment
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path));  // nothing left by the writer
}

TEST(SharedArrays, OnlyOnIpcInAPrivateDirectory) {
  PrivateDirectory dir;
  std::string why;
  EXPECT_TRUE(shared_arrays_possible("ipc://" + dir.path + "/solid.sock", &why)) << why;
  EXPECT_FALSE(shared_arrays_possible("tcp://127.0.0.1:5555", &why));
  EXPECT_EQ(why, "not an ipc endpoint");
  ::chmod(dir.path.c_str(), 0755);
  EXPECT_FALSE(shared_arrays_possible("ipc://" + dir.path + "/solid.sock", &why));
  EXPECT_EQ(why, dir.path + " is not a private (0700) directory of this user");
  EXPECT_EQ(ipc_directory("ipc://solid.sock"), ".");
}
