#pragma once
/// @file chunk_compressor.hpp
/// Shuffles and deflates HDF5 chunks on a background thread, in exactly the byte format of
/// HDF5's shuffle + deflate filter pipeline, so that the caller can store them with
/// H5Dwrite_chunk and any HDF5 reader (h5py) decompresses them as usual.
///
/// Why not let HDF5 apply the filters: compressing the interface arrays of a paper-scale shell
/// (3 × 5 MB per step) takes longer than an HDF5 call should block the coupler's lockstep loop,
/// and the HDF5 library must stay single-threaded (the observables file is written by the
/// coupler's thread). Here only the CPU-bound part runs on the worker, while the participants
/// compute; every HDF5 call stays on the caller's thread.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace lbmlsm::coupler {

class ChunkCompressor {
 public:
  /// One array to compress: `values` cut into chunks of `chunk_values` doubles (the last one
  /// zero-padded to full size, as HDF5 stores edge chunks). `tag` is the caller's.
  struct Job {
    int tag = 0;
    std::int64_t row = 0;
    std::vector<double> values;
    std::size_t chunk_values = 0;
    std::vector<std::string> chunks;  // filled by the worker: one compressed blob per chunk
    std::string error;                // non-empty: compression failed (the caller throws)
  };

  /// `level` 1-9: shuffle + deflate at that zlib level; 0: chunks are stored raw.
  explicit ChunkCompressor(int level);
  ~ChunkCompressor();
  ChunkCompressor(const ChunkCompressor&) = delete;
  ChunkCompressor& operator=(const ChunkCompressor&) = delete;

  /// Queues a job; blocks while `max_pending` jobs are already waiting (bounded memory).
  void submit(Job job, std::size_t max_pending);
  /// Returns the finished jobs in submission order; with `wait_all`, first waits until every
  /// submitted job is finished.
  std::vector<Job> take_finished(bool wait_all);

  /// Seconds the worker spent compressing (for the overhead report).
  double busy_seconds() const;

 private:
  void work();
  void compress(Job& job) const;

  int level_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Job> pending_;   // submitted, not yet started
  std::deque<Job> finished_;  // compressed, not yet taken
  bool working_ = false;      // the worker holds a job
  bool stop_ = false;
  double busy_seconds_ = 0;
  std::thread worker_;
};

}  // namespace lbmlsm::coupler
