#pragma once
// MCAP files (https://mcap.dev/spec, major version 0), as rosbag2's
// rosbag2_storage_mcap writes them: profile "ros2", schemas "ros2msg"/"ros2idl",
// message encoding "cdr".
//
// File layout:  <magic><Header><data records...><DataEnd>[summary][summary offsets]<Footer><magic>
// magic = 89 4D 43 41 50 30 0D 0A; a record = opcode u8, content length u64 LE,
// content. Integers are little endian; a string is u32 length + bytes; byte
// arrays in Schema are u32-length-prefixed; Chunk records are u64-prefixed;
// maps and arrays are u32 byte-length-prefixed.
//
// Two layers:
//  * pure parsing (no I/O, never throws, fuzzed): split_record() cuts one record
//    off a byte span; parse_*() read one record's content; decompress_chunk()
//    inflates a Chunk's records ("" none, "lz4" = LZ4 frame, "zstd" = zstd frame);
//  * McapReader: maps a file read-only and yields its messages in file order,
//    expanding chunks, checking CRCs where the writer stored them (chunk
//    uncompressed_crc, DataEnd data_section_crc, Footer summary_crc; zero = not
//    stored). Any fault is a BagError naming the file and the byte offset.
//
// Thread rules: a McapReader belongs to one thread. Views it returns point into
// the mapped file or into its chunk buffer and stay valid until the next call
// to next().

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "agriloc/bag/bag_error.hpp"

namespace agriloc::bag::mcap {

using Bytes = std::span<const std::uint8_t>;

inline constexpr std::array<std::uint8_t, 8> kMagic{0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Outcome of a pure parse step.
enum class Parse : std::uint8_t {
  kOk,
  kTruncated,  ///< the bytes end inside the record
  kMalformed,  ///< `why` says what is wrong
};

/// One record: opcode and content (the bytes after the u64 length).
struct RecordView {
  std::uint8_t op{0};
  Bytes content{};
};

/// Cuts the record at the front of `bytes`; `size` = 9 + content length.
/// kTruncated if `bytes` ends inside it (including fewer than 9 bytes).
[[nodiscard]] Parse split_record(Bytes bytes, RecordView& out, std::size_t& size) noexcept;

struct Header {
  std::string_view profile;
  std::string_view library;
};
struct Schema {
  std::uint16_t id{0};
  std::string_view name;      ///< rosbag2: the ROS type, "sensor_msgs/msg/LaserScan"
  std::string_view encoding;  ///< "ros2msg", "ros2idl", ...
  Bytes data{};
};
struct Channel {
  std::uint16_t id{0};
  std::uint16_t schema_id{0};  ///< 0 = no schema
  std::string_view topic;
  std::string_view message_encoding;  ///< rosbag2: "cdr"
};
struct Message {
  std::uint16_t channel_id{0};
  std::uint32_t sequence{0};
  std::uint64_t log_time_ns{0};
  std::uint64_t publish_time_ns{0};
  Bytes data{};
};
struct Chunk {
  std::uint64_t message_start_time_ns{0};
  std::uint64_t message_end_time_ns{0};
  std::uint64_t uncompressed_size{0};
  std::uint32_t uncompressed_crc{0};  ///< 0 = not stored
  std::string_view compression;       ///< "", "lz4", "zstd"
  Bytes records{};                    ///< compressed bytes
};
struct Footer {
  std::uint64_t summary_start{0};         ///< 0 = no summary section
  std::uint64_t summary_offset_start{0};  ///< 0 = no summary offset section
  std::uint32_t summary_crc{0};           ///< 0 = not stored
};

// Record content parsers: `content` is RecordView::content of the matching
// opcode. Trailing bytes after the known fields are allowed (the spec lets
// later minor versions append fields). kTruncated is reported as kMalformed
// here: the record length says where the content ends.
[[nodiscard]] Parse parse_header(Bytes content, Header& out, std::string& why);
[[nodiscard]] Parse parse_schema(Bytes content, Schema& out, std::string& why);
[[nodiscard]] Parse parse_channel(Bytes content, Channel& out, std::string& why);
[[nodiscard]] Parse parse_message(Bytes content, Message& out, std::string& why);
[[nodiscard]] Parse parse_chunk(Bytes content, Chunk& out, std::string& why);
[[nodiscard]] Parse parse_data_end(Bytes content, std::uint32_t& data_section_crc, std::string& why);
[[nodiscard]] Parse parse_footer(Bytes content, Footer& out, std::string& why);

/// CRC-32 (ISO-HDLC, as zlib's crc32) of `bytes`, continuing from `crc`
/// (start with 0).
[[nodiscard]] std::uint32_t crc32(Bytes bytes, std::uint32_t crc = 0) noexcept;

/// The largest uncompressed chunk accepted (a corrupt size must not make the
/// reader allocate gigabytes). rosbag2 writes chunks of about 1 MiB.
inline constexpr std::uint64_t kMaxChunkBytes = 1ull << 30;

/// Inflates `chunk.records` into `out` (resized to chunk.uncompressed_size) and
/// checks the size and, if stored, the CRC. False with `why` on any fault:
/// unknown compression, corrupt stream, size or CRC mismatch.
[[nodiscard]] bool decompress_chunk(const Chunk& chunk, std::vector<std::uint8_t>& out, std::string& why);

/// A channel as the reader reports it (strings owned).
struct ChannelInfo {
  std::uint16_t id{0};
  std::string topic;
  std::string message_encoding;
  std::string schema_name;      ///< ROS type, or "" without schema
  std::string schema_encoding;
};

/// A message yielded by McapReader::next().
struct MessageView {
  const ChannelInfo* channel{nullptr};
  std::uint64_t log_time_ns{0};
  std::uint64_t publish_time_ns{0};
  Bytes data{};
};

/// Linear reader over one MCAP file.
class McapReader {
 public:
  /// Opens and maps `path`, checks both magics and the Header record, and, if
  /// the footer stores one, the summary CRC. Throws BagError.
  explicit McapReader(const std::string& path);
  /// The same over bytes in memory (not copied: they must outlive the
  /// reader); `name` stands for the file in error messages.
  McapReader(const std::string& name, Bytes bytes);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  /// Next message in file order; false after the data section. Throws
  /// BagError on a malformed record, an unknown channel, a bad CRC, a failed
  /// decompression, or a file that ends early.
  bool next(MessageView& out);

  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] std::string_view profile() const noexcept { return profile_; }
  [[nodiscard]] std::uint64_t file_size() const noexcept { return size_; }
  /// Channels seen so far (all of them once next() returned false).
  [[nodiscard]] const std::unordered_map<std::uint16_t, ChannelInfo>& channels() const noexcept {
    return channels_;
  }
  /// Chunks read so far, by compression ("" = none).
  [[nodiscard]] const std::unordered_map<std::string, std::uint64_t>& chunks() const noexcept { return chunks_; }

 private:
  void open();
  [[noreturn]] void fail(BagErrc code, std::uint64_t offset, const std::string& what) const;
  /// Handles one data-section record; true if it set `out` to a message.
  bool handle(const RecordView& r, std::uint64_t offset, bool in_chunk, MessageView& out);
  void check_data_crc(std::uint64_t data_end_offset, std::uint32_t stored) const;

  std::string path_;
  const std::uint8_t* data_{nullptr};
  std::uint64_t size_{0};
  bool mapped_{false};
  std::string profile_;
  std::uint64_t pos_{0};           ///< next data-section record
  std::uint64_t header_end_{0};
  bool data_done_{false};
  std::vector<std::uint8_t> chunk_buf_;
  std::uint64_t chunk_pos_{0};     ///< next record inside chunk_buf_
  std::uint64_t chunk_size_{0};    ///< 0 = not inside a chunk
  std::uint64_t chunk_offset_{0};  ///< file offset of the chunk being expanded
  std::unordered_map<std::uint16_t, std::pair<std::string, std::string>> schemas_;
  std::unordered_map<std::uint16_t, ChannelInfo> channels_;
  std::unordered_map<std::string, std::uint64_t> chunks_;
};

}  // namespace agriloc::bag::mcap
