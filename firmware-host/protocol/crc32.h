// CRC-32/ISO-HDLC (the CRC of Ethernet, zlib and PNG): reflected polynomial 0x04C11DB7 (0xEDB88320
// reflected), initial value 0xFFFFFFFF, final XOR 0xFFFFFFFF. Check value: Crc32("123456789") = 0xCBF43926.
// Table-driven (1 KiB table in flash), incremental so a frame can be checked while it arrives.
#pragma once

#include <cstdint>
#include <span>

namespace nacre::proto {

inline constexpr uint32_t kCrc32Init = 0xFFFFFFFFu;

// Feeds `bytes` into a running (pre-final-XOR) CRC state; start from kCrc32Init.
uint32_t Crc32Update(uint32_t state, std::span<const uint8_t> bytes);
inline uint32_t Crc32Final(uint32_t state) { return state ^ 0xFFFFFFFFu; }
inline uint32_t Crc32(std::span<const uint8_t> bytes) { return Crc32Final(Crc32Update(kCrc32Init, bytes)); }

}  // namespace nacre::proto
