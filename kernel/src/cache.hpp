// ctx3d kernel (internal) — the node-output cache on disk. It knows entries by key, their
// files and their meta.json; it knows nothing of nodes, graphs or port types (the Runner
// turns a node into a key and its outputs into files).
//
//   DIR/objects/ab/abcd...   one entry: meta.json, out.PORT.I.bin, files/ (what the node wrote)
//                            (a scene a chunked writer made: out.PORT.I.part.J.bin, its chunks)
//   DIR/tmp/                 entries being written; published by rename, so a reader never
//                            sees a torn entry and two writers of one key keep the first
//   DIR/index/G/NODE.json    the last key components of a node of graph file G (--explain)
//   DIR/parts/W/N/I          the key of the entry holding part I of N of the output keyed W
//                            (a --shard run's share of a reader's scenes)
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ctx3d/data.hpp"  // CTX3D_API

namespace ctx3d {

// A file a node read: checked before its entry is reused (re-hashed when size or mtime differ).
struct FileRead {
  std::string path, sha1;
  uint64_t size = 0;
  int64_t mtime = 0;
};
bool stat_file(const std::string& path, uint64_t& size, int64_t& mtime);
FileRead hash_read(const std::string& path);  // throws when the file cannot be read

class CTX3D_API CacheStore {
 public:
  // A shared lock on an entry (flock on its meta.json) for as long as a run may read it:
  // eviction, in this process or another, skips an entry someone holds.
  class Lease {
   public:
    Lease() = default;
    explicit Lease(int fd) : fd_(fd) {}
    Lease(Lease&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
    Lease& operator=(Lease&& o) noexcept;
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    ~Lease();
    explicit operator bool() const { return fd_ >= 0; }

   private:
    int fd_ = -1;
  };

  CacheStore() = default;
  CacheStore(std::string dir, uint64_t max_bytes, uint64_t min_free = 0)
      : dir_(std::move(dir)), max_bytes_(max_bytes), min_free_(min_free) {}
  const std::string& dir() const { return dir_; }
  uint64_t max_bytes() const { return max_bytes_; }
  // What the cache leaves free on its disk for everything else (runs, other caches, builds).
  uint64_t min_free() const { return min_free_; }
  // Bytes free for this user on the cache folder's file system (of its nearest existing
  // parent before the folder is made); UINT64_MAX when the file system cannot be asked.
  uint64_t disk_available() const;

  std::string entry_dir(const std::string& key) const;
  std::string index_file(const std::string& graph_file, const std::string& node) const;

  // The entry's meta.json when the entry is complete (every output and written file
  // present) and every file it read is unchanged; `reads` gets those files.
  std::optional<nlohmann::json> find(const std::string& key, std::vector<FileRead>& reads) const;
  // Copies the files the entry's node wrote into `into` (a run folder); their paths.
  std::vector<std::string> restore_files(const std::string& key, const nlohmann::json& meta, const std::string& into) const;
  // Marks an entry as just used (least-recently-used eviction goes by it).
  void mark_used(const std::string& key) const;
  // Holds the entry against eviction (an empty lease when it does not exist).
  Lease lease(const std::string& key) const;

  enum class Published { Stored, Exists, TooBig };
  // Writes a new entry: `fill(tmp)` writes its files into tmp and returns its meta.json;
  // the entry is published by rename. A stale entry under the key (find() refuses it) is
  // replaced unless someone holds it; a valid one stays (Exists, fill not called). One entry may take at most a quarter of the limit
  // (TooBig: nothing stored; `bytes` says how much it would have taken). `whole`: the new
  // entry holds every value whole, and replaces a valid one that holds some in chunks.
  Published publish(const std::string& key, const std::function<nlohmann::json(const std::string& tmp)>& fill,
                    uint64_t& bytes, bool whole = false) const;
  // Removes least recently used entries until the cache holds at most `target` bytes (0:
  // its limit), never one that is leased (by any process); how many. `remaining`: the
  // bytes left in the entries.
  std::size_t evict(uint64_t target = 0, uint64_t* remaining = nullptr) const;
  // The same, to free `bytes` from what the entries hold now (one walk of the cache).
  std::size_t free_up(uint64_t bytes, uint64_t* remaining = nullptr) const;

  // Part I of N of the output keyed `whole` is the entry `part` (shards of one node).
  void note_part(const std::string& whole, int i, int n, const std::string& part) const;
  // Every complete set of parts noted for `whole`, each in part order, fewest parts first.
  std::vector<std::vector<std::string>> parts(const std::string& whole) const;

  static uint64_t dir_bytes(const std::string& dir);

 private:
  // Eviction down to target_of(the bytes the entries hold).
  std::size_t evict_to(const std::function<uint64_t(uint64_t)>& target_of, uint64_t* remaining) const;
  std::string dir_;
  uint64_t max_bytes_ = 20ull << 30;
  uint64_t min_free_ = 0;
};

}  // namespace ctx3d
