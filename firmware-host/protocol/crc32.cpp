#include "firmware-host/protocol/crc32.h"

#include <array>

namespace nacre::proto {
namespace {

constexpr std::array<uint32_t, 256> MakeTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
    table[i] = c;
  }
  return table;
}
constexpr std::array<uint32_t, 256> kTable = MakeTable();

}  // namespace

uint32_t Crc32Update(uint32_t state, std::span<const uint8_t> bytes) {
  for (uint8_t b : bytes) state = kTable[(state ^ b) & 0xFFu] ^ (state >> 8);
  return state;
}

}  // namespace nacre::proto
