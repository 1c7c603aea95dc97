// A 64-bit finaliser (MurmurHash3's fmix64) for decisions that must not depend on threads
// or run order: which negatives a feature stage keeps, where a fill point is jittered.
#pragma once

#include <cstdint>

namespace ctx3d {

inline uint64_t fmix64(uint64_t h) {
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdull;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ull;
  h ^= h >> 33;
  return h;
}

}  // namespace ctx3d
