// FNV-1a, 64 bits (Fowler, Noll & Vo; the offset basis and prime of the IETF draft
// draft-eastlake-fnv): a checksum of a file's bytes and the name of a cache entry. Not cryptographic.
#pragma once

#include <cstdint>
#include <string_view>

namespace nacre {

inline uint64_t Fnv1a64(std::string_view bytes) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : bytes) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
  return h;
}

}  // namespace nacre
