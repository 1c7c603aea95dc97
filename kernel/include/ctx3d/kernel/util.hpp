// ctx3d kernel — small utilities shared by the kernel, the CLI and the tests.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "ctx3d/data.hpp"

namespace ctx3d {

// Nearest candidate by edit distance, or "" when nothing is close enough to suggest.
CTX3D_API std::string nearest_name(const std::string& word, const std::vector<std::string>& candidates);
// " (did you mean 'x'?)" or "".
CTX3D_API std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

// Incremental SHA-1, hex digests. Used for cache keys and input file hashes.
class CTX3D_API Hasher {
 public:
  Hasher();
  ~Hasher();
  Hasher(const Hasher&) = delete;
  Hasher& operator=(const Hasher&) = delete;
  Hasher& add(const void* p, std::size_t n);
  Hasher& add(const std::string& s);  // length-prefixed, so fields never run together
  std::string hex();

 private:
  struct Impl;
  Impl* impl_;
};
CTX3D_API std::string sha1_hex(const std::string& s);
CTX3D_API std::string file_sha1(const std::string& path);  // throws Error when unreadable
CTX3D_API uint64_t mix_seed(uint64_t a, const std::string& b);

CTX3D_API std::string read_text_file(const std::string& path);  // throws Error
// Write through a temporary name and rename, so readers never see a partial file.
CTX3D_API void write_file_atomic(const std::string& path, const std::string& content);

// Peak resident set size of the process so far, and the current one, in bytes.
CTX3D_API std::size_t current_rss_bytes();

// A process-wide mutex by name, shared by every plugin (a static mutex in a plugin would
// be one per library). For libraries that are not thread-safe: LIBSVM's model I/O calls
// setlocale, and its rand() state is global.
CTX3D_API std::mutex& named_mutex(const std::string& name);

CTX3D_API std::string join(const std::vector<std::string>& v, const std::string& sep);
CTX3D_API std::vector<std::string> split(const std::string& s, char sep);
CTX3D_API std::string trim(const std::string& s);
// One CSV line's cells: commas inside "..." do not split, quotes and '\r' are dropped.
CTX3D_API std::vector<std::string> split_csv_line(const std::string& line);

}  // namespace ctx3d
