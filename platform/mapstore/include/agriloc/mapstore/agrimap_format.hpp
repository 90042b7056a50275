#pragma once
// The compiled map file (.agrimap), format version 1. See docs/maps.md.
//
// Layout (all integers little-endian, reals IEEE-754 binary64):
//
//   [header, kHeaderBytes]  magic "AGRIMAP\x1a", version, geometry, distance
//                           cap, source hash, index position, file size,
//                           CRC32C of the header's other bytes (last 4 bytes)
//   [tile payloads]         one zstd frame per stored tile, in any order
//   [tile index]            tiles_x * tiles_y entries of kIndexEntryBytes,
//                           row-major from tile (0, 0) at the map origin;
//                           CRC32C of the whole index in the header
//
// A tile covers kTileCells x kTileCells cells of the occupancy grid (cell
// (col, row) lies in tile (col / kTileCells, row / kTileCells)). Its payload,
// decompressed, is kTileRawBytes:
//   int8  occupancy[kTileCells^2]     row-major, map_server values (-1, 0..100)
//   uint16 squared_distance[kTileCells^2]  exact squared distance in cells from
//          the cell centre to the nearest occupied (>= 65) cell centre of the
//          WHOLE map, saturated at saturated_key = border^2 + 1 (border =
//          ceil(distance_cap_m / resolution)); little-endian
// Cells beyond the map's edge (in the last tile column/row) hold -1 and the
// saturated key. A tile whose cells inside the map are all one non-occupied
// value with no occupied cell within the cap is stored as nothing (kUniform).
//
// Everything here is plain data and pure functions (no I/O).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace agriloc::mapstore {

inline constexpr std::array<char, 8> kMagic{'A', 'G', 'R', 'I', 'M', 'A', 'P', '\x1a'};
inline constexpr std::uint32_t kFormatVersion = 1;
inline constexpr std::uint32_t kHeaderBytes = 160;
inline constexpr std::uint32_t kIndexEntryBytes = 24;
inline constexpr int kTileShift = 8;
inline constexpr int kTileCells = 1 << kTileShift;  ///< 256 cells = 12.8 m at 0.05 m
inline constexpr std::size_t kTileCellCount = static_cast<std::size_t>(kTileCells) * kTileCells;
inline constexpr std::size_t kTileRawBytes = kTileCellCount * 3;  ///< int8 + uint16 per cell
/// Largest border (distance cap in cells): keeps keys in uint16 and exact.
inline constexpr int kMaxBorderCells = 250;
/// Occupied threshold of the distance field (map_server's occupied_thresh 0.65).
inline constexpr std::int8_t kOccupiedValue = 65;

enum class TileKind : std::uint32_t {
  kUniform = 0,  ///< not stored: every cell holds `uniform_value`, every key saturated
  kZstd = 1,     ///< a zstd frame of kTileRawBytes at `offset`
};

struct Header {
  std::uint32_t version{kFormatVersion};
  std::uint32_t tile_cells{kTileCells};
  std::uint32_t width{0};   ///< map cells
  std::uint32_t height{0};  ///< map cells
  std::uint32_t tiles_x{0};
  std::uint32_t tiles_y{0};
  double resolution_m{0.05};
  double origin_x_m{0.0};
  double origin_y_m{0.0};
  double origin_yaw_rad{0.0};
  double distance_cap_m{0.0};      ///< distances are exact up to border cells
  std::uint32_t border_cells{0};   ///< ceil(distance_cap_m / resolution_m)
  std::uint32_t saturated_key{0};  ///< border^2 + 1
  std::uint64_t source_hash{0};    ///< source_hash() of the YAML and image bytes
  std::uint64_t source_bytes{0};   ///< YAML + image bytes hashed
  std::uint64_t index_offset{0};
  std::uint64_t index_bytes{0};
  std::uint32_t index_crc{0};
  std::uint32_t stored_tiles{0};
  std::uint64_t file_bytes{0};      ///< whole file (detects truncation and appended bytes)
  std::uint64_t occupied_cells{0};
  std::uint32_t max_stored_bytes{0};  ///< largest tile payload
};

struct IndexEntry {
  std::uint64_t offset{0};
  std::uint32_t stored_bytes{0};
  std::uint32_t crc{0};  ///< CRC32C of the stored payload
  TileKind kind{TileKind::kUniform};
  std::int32_t uniform_value{-1};
};

/// CRC32C (Castagnoli, reflected 0x82F63B78), continuing from `crc` (0 to start).
[[nodiscard]] std::uint32_t crc32c(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0) noexcept;

/// A 64-bit non-cryptographic hash for "is this the same source" (streamed:
/// feed chunks of any size, the result depends only on the bytes).
class SourceHasher {
 public:
  void update(std::span<const std::uint8_t> bytes) noexcept;
  [[nodiscard]] std::uint64_t digest() const noexcept;
  [[nodiscard]] std::uint64_t bytes() const noexcept { return total_; }

 private:
  void mix(std::uint64_t word) noexcept;
  std::uint64_t state_{0x9E3779B97F4A7C15ULL};
  std::uint64_t total_{0};
  std::array<std::uint8_t, 8> pending_{};
  std::size_t pending_n_{0};
};

/// Header <-> bytes. encode writes the CRC; decode does not check anything.
void encode_header(const Header& h, std::span<std::uint8_t, kHeaderBytes> out) noexcept;
[[nodiscard]] Header decode_header(std::span<const std::uint8_t, kHeaderBytes> in) noexcept;
/// CRC32C stored in the header and the one computed over its bytes.
[[nodiscard]] std::uint32_t stored_header_crc(std::span<const std::uint8_t, kHeaderBytes> in) noexcept;
[[nodiscard]] std::uint32_t computed_header_crc(std::span<const std::uint8_t, kHeaderBytes> in) noexcept;

void encode_entry(const IndexEntry& e, std::span<std::uint8_t, kIndexEntryBytes> out) noexcept;
[[nodiscard]] IndexEntry decode_entry(std::span<const std::uint8_t, kIndexEntryBytes> in) noexcept;

}  // namespace agriloc::mapstore
