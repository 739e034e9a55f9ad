#include "chunk_compressor.hpp"

#include <zlib.h>

#include <cstring>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/stopwatch.hpp"

namespace lbmlsm::coupler {

ChunkCompressor::ChunkCompressor(int level) : level_(level) {
  LBMLSM_CHECK(level >= 0 && level <= 9, "trace compression level " << level << " is not in 0..9");
  worker_ = std::thread([this] { work(); });
}

ChunkCompressor::~ChunkCompressor() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  worker_.join();
}

void ChunkCompressor::submit(Job job, std::size_t max_pending) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return pending_.size() < max_pending; });
  pending_.push_back(std::move(job));
  changed_.notify_all();
}

std::vector<ChunkCompressor::Job> ChunkCompressor::take_finished(bool wait_all) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (wait_all) changed_.wait(lock, [&] { return pending_.empty() && !working_; });
  std::vector<Job> out;
  out.reserve(finished_.size());
  while (!finished_.empty()) {
    out.push_back(std::move(finished_.front()));
    finished_.pop_front();
  }
  return out;
}

double ChunkCompressor::busy_seconds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return busy_seconds_;
}

void ChunkCompressor::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return stop_ || !pending_.empty(); });
    if (pending_.empty()) return;  // stop_ and nothing left
    Job job = std::move(pending_.front());
    pending_.pop_front();
    working_ = true;
    changed_.notify_all();  // a blocked submit() may go on
    lock.unlock();
    Stopwatch clock;
    compress(job);
    const double seconds = clock.seconds();
    lock.lock();
    busy_seconds_ += seconds;
    finished_.push_back(std::move(job));
    working_ = false;
    changed_.notify_all();
  }
}

void ChunkCompressor::compress(Job& job) const {
  LBMLSM_ASSERT(job.chunk_values > 0);
  const std::size_t n = job.values.size();
  const std::size_t count = (n + job.chunk_values - 1) / job.chunk_values;
  const std::size_t chunk_bytes = job.chunk_values * sizeof(double);
  std::vector<unsigned char> raw(chunk_bytes), shuffled(chunk_bytes);
  job.chunks.resize(count);
  for (std::size_t c = 0; c < count; ++c) {
    const std::size_t first = c * job.chunk_values;
    const std::size_t values = std::min(job.chunk_values, n - first);
    std::fill(raw.begin(), raw.end(), 0);
    std::memcpy(raw.data(), job.values.data() + first, values * sizeof(double));
    if (level_ == 0) {
      job.chunks[c].assign(reinterpret_cast<const char*>(raw.data()), chunk_bytes);
      continue;
    }
    // HDF5's shuffle filter: byte b of element i goes to position b * elements + i, so the
    // slowly varying sign/exponent bytes of neighbouring doubles end up next to each other.
    const std::size_t elements = job.chunk_values;
    for (std::size_t i = 0; i < elements; ++i)
      for (std::size_t b = 0; b < sizeof(double); ++b)
        shuffled[b * elements + i] = raw[i * sizeof(double) + b];
    // HDF5's deflate filter: a zlib stream (compress2) of the shuffled chunk.
    uLongf size = compressBound(static_cast<uLong>(chunk_bytes));
    std::string out(size, '\0');
    const int status = compress2(reinterpret_cast<Bytef*>(out.data()), &size, shuffled.data(),
                                 static_cast<uLong>(chunk_bytes), level_);
    if (status != Z_OK) {  // no throw on the worker thread: the caller reports it
      job.error = "trace: zlib compress2 failed with status " + std::to_string(status);
      return;
    }
    out.resize(size);
    job.chunks[c] = std::move(out);
  }
}

}  // namespace lbmlsm::coupler
