// ctx3d — data flowing between stages.
//
// Every value on a graph edge is a ctx3d::Data. Its type is identified by a stable
// string (type_name()), never by typeid: plugins are separate shared libraries built
// with hidden visibility, so RTTI addresses differ between them. Data is immutable once
// a stage has emitted it, so many consumers may read it concurrently.
#pragma once

#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <istream>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#define CTX3D_API __attribute__((visibility("default")))

namespace ctx3d {

class CTX3D_API Data {
 public:
  virtual ~Data();
  // Stable name of the port type ("scene", "samples", ...).
  virtual const char* type_name() const = 0;
  // Binary serialisation; the kernel's cache and writers rely on it.
  virtual void save(std::ostream& out) const = 0;
  // One line for logs and the manifest ("307200 points, room kitchen").
  virtual std::string summary() const { return {}; }
};

using DataPtr = std::shared_ptr<const Data>;

// Checked downcast by type name. Returns null when the type differs.
template <class T>
std::shared_ptr<const T> data_cast(const DataPtr& d) {
  if (!d || std::strcmp(d->type_name(), T::kType) != 0) return nullptr;
  return std::static_pointer_cast<const T>(d);
}

// Errors raised by the kernel on behalf of a stage (bad input, bad data).
struct CTX3D_API Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// An allocator for large numeric buffers (feature matrices): elements are not zeroed on
// resize (the producer writes every one), and buffers of 8 MiB or more are 2 MiB-aligned
// and marked for transparent huge pages, so filling them costs a few page faults instead
// of one per 4 KiB.
template <class T>
struct BufferAllocator {
  using value_type = T;
  BufferAllocator() = default;
  template <class U>
  BufferAllocator(const BufferAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    std::size_t bytes = n * sizeof(T);
    if (bytes >= (8u << 20)) {
      constexpr std::size_t huge = 2u << 20;
      std::size_t rounded = (bytes + huge - 1) / huge * huge;
      void* p = std::aligned_alloc(huge, rounded);
      if (!p) throw std::bad_alloc();
      ::madvise(p, rounded, MADV_HUGEPAGE);
      return static_cast<T*>(p);
    }
    void* p = std::malloc(bytes ? bytes : 1);
    if (!p) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }
  template <class U>
  void construct(U* p) noexcept { ::new (static_cast<void*>(p)) U; }  // default-init: no zeroing
  template <class U, class... A>
  void construct(U* p, A&&... a) { ::new (static_cast<void*>(p)) U(std::forward<A>(a)...); }
  template <class U>
  bool operator==(const BufferAllocator<U>&) const noexcept { return true; }
  template <class U>
  bool operator!=(const BufferAllocator<U>&) const noexcept { return false; }
};
using FloatBuffer = std::vector<float, BufferAllocator<float>>;

// ---- little-endian binary helpers for save()/load() -------------------------------
namespace io {

template <class T>
void put(std::ostream& o, const T& v) {
  static_assert(std::is_trivially_copyable<T>::value, "put: trivially copyable only");
  o.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
inline void put_str(std::ostream& o, const std::string& s) {
  put<uint64_t>(o, s.size());
  o.write(s.data(), static_cast<std::streamsize>(s.size()));
}
template <class T, class A>
void put_vec(std::ostream& o, const std::vector<T, A>& v) {
  static_assert(std::is_trivially_copyable<T>::value, "put_vec: trivially copyable only");
  put<uint64_t>(o, v.size());
  if (!v.empty()) o.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(T)));
}

template <class T>
T get(std::istream& i) {
  T v{};
  if (!i.read(reinterpret_cast<char*>(&v), sizeof(T))) throw Error("truncated data (reading a value)");
  return v;
}
inline std::string get_str(std::istream& i) {
  auto n = get<uint64_t>(i);
  if (n > (1ull << 34)) throw Error("corrupt data (string length)");
  std::string s(n, '\0');
  if (n && !i.read(&s[0], static_cast<std::streamsize>(n))) throw Error("truncated data (reading a string)");
  return s;
}
template <class T, class A = std::allocator<T>>
std::vector<T, A> get_vec(std::istream& i) {
  auto n = get<uint64_t>(i);
  if (n > (1ull << 36) / sizeof(T)) throw Error("corrupt data (array length)");
  std::vector<T, A> v(n);
  if (n && !i.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T))))
    throw Error("truncated data (reading an array)");
  return v;
}
// A tag at the start of each saved value so a loader can refuse foreign bytes.
inline void put_tag(std::ostream& o, const char* type, uint32_t version) {
  put_str(o, type);
  put<uint32_t>(o, version);
}
inline uint32_t expect_tag(std::istream& i, const char* type) {
  auto t = get_str(i);
  if (t != type) throw Error(std::string("expected saved '") + type + "', found '" + t + "'");
  return get<uint32_t>(i);
}

}  // namespace io
}  // namespace ctx3d
