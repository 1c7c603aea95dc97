// ctx3d kernel — the node-output cache on disk (cache.hpp).
#include "cache.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include "ctx3d/data.hpp"
#include "ctx3d/kernel/util.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace ctx3d {

bool stat_file(const std::string& path, uint64_t& size, int64_t& mtime) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) return false;
  size = static_cast<uint64_t>(st.st_size);
  mtime = static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000ll + st.st_mtim.tv_nsec;
  return true;
}

FileRead hash_read(const std::string& path) {
  FileRead f;
  f.path = fs::absolute(path).lexically_normal().string();
  if (!stat_file(f.path, f.size, f.mtime)) throw Error("cannot read file '" + path + "'");
  f.sha1 = file_sha1(f.path);
  return f;
}

std::string CacheStore::entry_dir(const std::string& key) const { return dir_ + "/objects/" + key.substr(0, 2) + "/" + key; }

void CacheStore::note_part(const std::string& whole, int i, int n, const std::string& part) const {
  auto f = dir_ + "/parts/" + whole + "/" + std::to_string(n) + "/" + std::to_string(i);
  fs::create_directories(fs::path(f).parent_path());
  write_file_atomic(f, part);
}

std::vector<std::vector<std::string>> CacheStore::parts(const std::string& whole) const {
  std::vector<std::pair<int, std::vector<std::string>>> sets;
  std::error_code ec;
  for (auto& d : fs::directory_iterator(dir_ + "/parts/" + whole, ec)) {
    int n = 0;
    try {
      n = std::stoi(d.path().filename().string());
    } catch (...) {
      continue;
    }
    std::vector<std::string> keys;
    for (int i = 0; i < n; ++i) {
      std::ifstream in(d.path() / std::to_string(i));
      std::string key;
      if (!(in >> key)) break;
      keys.push_back(key);
    }
    if (n > 0 && static_cast<int>(keys.size()) == n) sets.emplace_back(n, std::move(keys));
  }
  std::sort(sets.begin(), sets.end());
  std::vector<std::vector<std::string>> out;
  for (auto& s : sets) out.push_back(std::move(s.second));
  return out;
}

std::string CacheStore::index_file(const std::string& graph_file, const std::string& node) const {
  return dir_ + "/index/" + sha1_hex(fs::absolute(graph_file).lexically_normal().string()).substr(0, 12) + "/" + node + ".json";
}

std::optional<json> CacheStore::find(const std::string& key, std::vector<FileRead>& reads) const {
  auto dir = entry_dir(key);
  json meta;
  try {
    std::ifstream in(dir + "/meta.json");
    if (!in) return std::nullopt;
    in >> meta;
  } catch (...) {
    return std::nullopt;
  }
  reads.clear();
  try {
    for (auto& f : meta["reads"]) {
      FileRead fr;
      fr.path = f["path"];
      fr.sha1 = f["sha1"];
      fr.size = f["size"];
      fr.mtime = f["mtime"];
      uint64_t size;
      int64_t mtime;
      if (!stat_file(fr.path, size, mtime)) return std::nullopt;
      if ((size != fr.size || mtime != fr.mtime) && file_sha1(fr.path) != fr.sha1) return std::nullopt;
      reads.push_back(fr);
    }
    for (auto& [port, items] : meta["outputs"].items())
      for (auto& it : items) {
        if (it.contains("chunks")) {  // a scene stored as its chunks, one file each
          for (auto& f : it["chunks"])
            if (!fs::is_regular_file(dir + "/" + f.get<std::string>())) return std::nullopt;
        } else if (!fs::is_regular_file(dir + "/" + it["file"].get<std::string>())) {
          return std::nullopt;
        }
      }
    for (auto& rel : meta["files"])
      if (!fs::is_regular_file(fs::path(dir) / "files" / rel.get<std::string>())) return std::nullopt;
  } catch (...) {
    return std::nullopt;  // an entry another version wrote, or a torn file: not reusable
  }
  return meta;
}

std::vector<std::string> CacheStore::restore_files(const std::string& key, const json& meta, const std::string& into) const {
  auto dir = entry_dir(key);
  std::vector<std::string> written;
  for (auto& rel : meta["files"]) {
    auto dst = fs::path(into) / rel.get<std::string>();
    fs::create_directories(dst.parent_path());
    fs::copy_file(fs::path(dir) / "files" / rel.get<std::string>(), dst, fs::copy_options::overwrite_existing);
    written.push_back(rel);
  }
  return written;
}

CacheStore::Lease& CacheStore::Lease::operator=(Lease&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}
CacheStore::Lease::~Lease() {
  if (fd_ >= 0) ::close(fd_);  // closing drops the lock
}

CacheStore::Lease CacheStore::lease(const std::string& key) const {
  int fd = ::open((entry_dir(key) + "/meta.json").c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Lease();
  if (::flock(fd, LOCK_SH) != 0) {
    ::close(fd);
    return Lease();
  }
  return Lease(fd);
}

void CacheStore::mark_used(const std::string& key) const {
  std::error_code ec;
  fs::last_write_time(entry_dir(key) + "/meta.json", fs::file_time_type::clock::now(), ec);
}

CacheStore::Published CacheStore::publish(const std::string& key, const std::function<json(const std::string&)>& fill,
                                          uint64_t& bytes, bool whole) const {
  auto final_dir = entry_dir(key);
  bytes = 0;
  if (fs::exists(final_dir)) {
    // A stale entry (a file it read has changed, or it is incomplete) is replaced, unless
    // a run holds it; a valid one stays (it holds the same result), except that a whole
    // result replaces one stored as chunks (the whole one serves every reader).
    std::vector<FileRead> reads;
    if (auto meta = find(key, reads)) {
      bool chunked = false;
      for (auto& [port, items] : (*meta)["outputs"].items())
        for (auto& it : items) chunked = chunked || it.contains("chunks");
      if (!whole || !chunked) return Published::Exists;
    }
    int fd = ::open((final_dir + "/meta.json").c_str(), O_RDONLY | O_CLOEXEC);
    if (fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      return Published::Exists;
    }
    std::error_code ec;
    fs::remove_all(final_dir, ec);
    if (fd >= 0) ::close(fd);
    if (fs::exists(final_dir)) return Published::Exists;
  }
  static std::atomic<int> counter{0};
  auto tmp = dir_ + "/tmp/" + key + "." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  fs::create_directories(tmp);
  try {
    json meta = fill(tmp);
    std::ofstream o(tmp + "/meta.json");
    o << meta.dump(1);
    if (!o.flush()) throw Error("cannot write cache entry in " + tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  // A huge sample set is cheaper to recompute than to let it push everything else out.
  bytes = dir_bytes(tmp);
  std::error_code ec;
  if (bytes > max_bytes_ / 4) {
    fs::remove_all(tmp, ec);
    return Published::TooBig;
  }
  fs::create_directories(fs::path(final_dir).parent_path());
  fs::rename(tmp, final_dir, ec);
  if (ec) {
    fs::remove_all(tmp, ec);  // another process stored it first
    return Published::Exists;
  }
  return Published::Stored;
}

uint64_t CacheStore::disk_available() const {
  std::error_code ec;
  fs::path at = dir_.empty() ? fs::path(".") : fs::path(dir_);
  while (!at.empty() && !fs::exists(at, ec)) at = at.parent_path();
  auto sp = fs::space(at.empty() ? fs::path(".") : at, ec);
  return ec ? UINT64_MAX : static_cast<uint64_t>(sp.available);
}

uint64_t CacheStore::dir_bytes(const std::string& dir) {
  uint64_t n = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (it->is_regular_file(ec)) n += it->file_size(ec);
  return n;
}

std::size_t CacheStore::evict(uint64_t target, uint64_t* remaining) const {
  if (target == 0) target = max_bytes_;
  return evict_to([&](uint64_t) { return target; }, remaining);
}

std::size_t CacheStore::free_up(uint64_t bytes, uint64_t* remaining) const {
  return evict_to([&](uint64_t total) { return total > bytes ? total - bytes : 0; }, remaining);
}

std::size_t CacheStore::evict_to(const std::function<uint64_t(uint64_t)>& target_of, uint64_t* remaining) const {
  if (remaining) *remaining = 0;
  std::error_code ec;
  auto objects = fs::path(dir_) / "objects";
  if (!fs::exists(objects, ec)) return 0;
  struct Entry {
    fs::path dir;
    fs::file_time_type used;
    uint64_t bytes;
  };
  std::vector<Entry> entries;
  uint64_t total = 0;
  for (auto& shard : fs::directory_iterator(objects, ec))
    for (auto& e : fs::directory_iterator(shard.path(), ec)) {
      Entry en{e.path(), fs::last_write_time(e.path() / "meta.json", ec), dir_bytes(e.path().string())};
      total += en.bytes;
      entries.push_back(en);
    }
  if (remaining) *remaining = total;
  const uint64_t target = target_of(total);
  if (total <= target) return 0;
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.used < b.used; });
  std::size_t removed = 0;
  for (auto& en : entries) {
    if (total <= target) break;
    // An entry a run holds (a Lease) is in use: skip it. The exclusive lock is held while
    // the entry goes, so no reader can take it half-removed.
    int fd = ::open((en.dir / "meta.json").c_str(), O_RDONLY | O_CLOEXEC);
    if (fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      continue;
    }
    fs::remove_all(en.dir, ec);
    if (fd >= 0) ::close(fd);
    total -= en.bytes;
    ++removed;
  }
  if (remaining) *remaining = total;
  return removed;
}

}  // namespace ctx3d
