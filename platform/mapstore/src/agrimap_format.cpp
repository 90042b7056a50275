#include "agriloc/mapstore/agrimap_format.hpp"

#include <bit>
#include <cstring>

namespace agriloc::mapstore {
namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? (c >> 1) ^ 0x82F63B78U : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr auto kCrcTable = make_crc_table();

void put32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void putf(std::uint8_t* p, double v) noexcept { put64(p, std::bit_cast<std::uint64_t>(v)); }
std::uint32_t get32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
std::uint64_t get64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}
double getf(const std::uint8_t* p) noexcept { return std::bit_cast<double>(get64(p)); }

constexpr std::size_t kCrcAt = kHeaderBytes - 4;

}  // namespace

std::uint32_t crc32c(std::span<const std::uint8_t> bytes, std::uint32_t crc) noexcept {
  std::uint32_t c = ~crc;
  for (const std::uint8_t b : bytes) c = kCrcTable[(c ^ b) & 0xFFU] ^ (c >> 8);
  return ~c;
}

void SourceHasher::mix(std::uint64_t w) noexcept {
  // Multiply-xorshift over 64-bit words (wyhash/murmur-style finaliser steps).
  state_ ^= w * 0xBF58476D1CE4E5B9ULL;
  state_ = std::rotl(state_, 31) * 0x94D049BB133111EBULL;
}

void SourceHasher::update(std::span<const std::uint8_t> bytes) noexcept {
  total_ += bytes.size();
  std::size_t i = 0;
  while (pending_n_ != 0 && i < bytes.size()) {
    pending_[pending_n_++] = bytes[i++];
    if (pending_n_ == 8) {
      mix(get64(pending_.data()));
      pending_n_ = 0;
    }
  }
  for (; i + 8 <= bytes.size(); i += 8) mix(get64(bytes.data() + i));
  for (; i < bytes.size(); ++i) pending_[pending_n_++] = bytes[i];
}

std::uint64_t SourceHasher::digest() const noexcept {
  SourceHasher h = *this;
  std::array<std::uint8_t, 8> tail{};
  std::memcpy(tail.data(), pending_.data(), pending_n_);
  h.mix(get64(tail.data()) ^ (static_cast<std::uint64_t>(pending_n_) << 56));
  h.mix(total_);
  std::uint64_t x = h.state_;
  x ^= x >> 33;
  x *= 0xFF51AFD7ED558CCDULL;
  x ^= x >> 33;
  return x;
}

void encode_header(const Header& h, std::span<std::uint8_t, kHeaderBytes> out) noexcept {
  std::uint8_t* p = out.data();
  std::memset(p, 0, kHeaderBytes);
  std::memcpy(p, kMagic.data(), kMagic.size());
  put32(p + 8, h.version);
  put32(p + 12, kHeaderBytes);
  put32(p + 16, h.tile_cells);
  put32(p + 20, h.max_stored_bytes);
  put32(p + 24, h.width);
  put32(p + 28, h.height);
  put32(p + 32, h.tiles_x);
  put32(p + 36, h.tiles_y);
  putf(p + 40, h.resolution_m);
  putf(p + 48, h.origin_x_m);
  putf(p + 56, h.origin_y_m);
  putf(p + 64, h.origin_yaw_rad);
  putf(p + 72, h.distance_cap_m);
  put32(p + 80, h.border_cells);
  put32(p + 84, h.saturated_key);
  put64(p + 88, h.source_hash);
  put64(p + 96, h.source_bytes);
  put64(p + 104, h.index_offset);
  put64(p + 112, h.index_bytes);
  put32(p + 120, h.index_crc);
  put32(p + 124, h.stored_tiles);
  put64(p + 128, h.file_bytes);
  put64(p + 136, h.occupied_cells);
  put32(p + kCrcAt, crc32c(std::span<const std::uint8_t>(p, kCrcAt)));
}

Header decode_header(std::span<const std::uint8_t, kHeaderBytes> in) noexcept {
  const std::uint8_t* p = in.data();
  Header h;
  h.version = get32(p + 8);
  h.tile_cells = get32(p + 16);
  h.max_stored_bytes = get32(p + 20);
  h.width = get32(p + 24);
  h.height = get32(p + 28);
  h.tiles_x = get32(p + 32);
  h.tiles_y = get32(p + 36);
  h.resolution_m = getf(p + 40);
  h.origin_x_m = getf(p + 48);
  h.origin_y_m = getf(p + 56);
  h.origin_yaw_rad = getf(p + 64);
  h.distance_cap_m = getf(p + 72);
  h.border_cells = get32(p + 80);
  h.saturated_key = get32(p + 84);
  h.source_hash = get64(p + 88);
  h.source_bytes = get64(p + 96);
  h.index_offset = get64(p + 104);
  h.index_bytes = get64(p + 112);
  h.index_crc = get32(p + 120);
  h.stored_tiles = get32(p + 124);
  h.file_bytes = get64(p + 128);
  h.occupied_cells = get64(p + 136);
  return h;
}

std::uint32_t stored_header_crc(std::span<const std::uint8_t, kHeaderBytes> in) noexcept {
  return get32(in.data() + kCrcAt);
}
std::uint32_t computed_header_crc(std::span<const std::uint8_t, kHeaderBytes> in) noexcept {
  return crc32c(std::span<const std::uint8_t>(in.data(), kCrcAt));
}

void encode_entry(const IndexEntry& e, std::span<std::uint8_t, kIndexEntryBytes> out) noexcept {
  std::uint8_t* p = out.data();
  put64(p, e.offset);
  put32(p + 8, e.stored_bytes);
  put32(p + 12, e.crc);
  put32(p + 16, static_cast<std::uint32_t>(e.kind));
  put32(p + 20, static_cast<std::uint32_t>(e.uniform_value));
}

IndexEntry decode_entry(std::span<const std::uint8_t, kIndexEntryBytes> in) noexcept {
  const std::uint8_t* p = in.data();
  IndexEntry e;
  e.offset = get64(p);
  e.stored_bytes = get32(p + 8);
  e.crc = get32(p + 12);
  e.kind = static_cast<TileKind>(get32(p + 16));
  e.uniform_value = static_cast<std::int32_t>(get32(p + 20));
  return e;
}

}  // namespace agriloc::mapstore
