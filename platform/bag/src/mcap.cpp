#include "agriloc/bag/mcap.hpp"

#include <fcntl.h>
#include <lz4frame.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>

namespace agriloc::bag {

const char* to_string(BagErrc e) noexcept {
  switch (e) {
    case BagErrc::kOpen: return "open";
    case BagErrc::kFormat: return "format";
    case BagErrc::kTruncated: return "truncated";
    case BagErrc::kCorrupt: return "corrupt";
    case BagErrc::kUnsupported: return "unsupported";
    case BagErrc::kMetadata: return "metadata";
    case BagErrc::kDecode: return "decode";
  }
  return "?";
}

}  // namespace agriloc::bag

namespace agriloc::bag::mcap {
namespace {

/// Little-endian field reader over one record's content.
class Fields {
 public:
  explicit Fields(Bytes b) : b_(b) {}
  bool u8(std::uint8_t& v) { return take(v); }
  bool u16(std::uint16_t& v) { return take(v); }
  bool u32(std::uint32_t& v) { return take(v); }
  bool u64(std::uint64_t& v) { return take(v); }
  bool str(std::string_view& v) {
    std::uint32_t n = 0;
    if (!u32(n) || n > b_.size() - pos_) return false;
    v = {reinterpret_cast<const char*>(b_.data() + pos_), n};
    pos_ += n;
    return true;
  }
  bool bytes32(Bytes& v) {
    std::uint32_t n = 0;
    if (!u32(n) || n > b_.size() - pos_) return false;
    v = b_.subspan(pos_, n);
    pos_ += n;
    return true;
  }
  bool bytes64(Bytes& v) {
    std::uint64_t n = 0;
    if (!u64(n) || n > b_.size() - pos_) return false;
    v = b_.subspan(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return true;
  }
  /// A u32-byte-length-prefixed map or array, skipped.
  bool skip32() {
    Bytes ignored;
    return bytes32(ignored);
  }
  Bytes rest() const { return b_.subspan(pos_); }

 private:
  template <typename T>
  bool take(T& v) {
    if (b_.size() - pos_ < sizeof(T)) return false;
    T r = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) r = static_cast<T>(r | (static_cast<T>(b_[pos_ + i]) << (8 * i)));
    v = r;
    pos_ += sizeof(T);
    return true;
  }
  Bytes b_;
  std::size_t pos_{0};
};

Parse bad(std::string& why, const char* what) {
  why = what;
  return Parse::kMalformed;
}

std::uint64_t le64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

struct CrcTable {
  std::array<std::uint32_t, 256> t{};
  CrcTable() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
  }
};

std::string hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08" PRIx32, v);
  return buf;
}

}  // namespace

Parse split_record(Bytes bytes, RecordView& out, std::size_t& size) noexcept {
  if (bytes.size() < 9) return Parse::kTruncated;
  const std::uint64_t n = le64(bytes.data() + 1);
  if (n > bytes.size() - 9) return Parse::kTruncated;
  out.op = bytes[0];
  out.content = bytes.subspan(9, static_cast<std::size_t>(n));
  size = 9 + static_cast<std::size_t>(n);
  return Parse::kOk;
}

Parse parse_header(Bytes content, Header& out, std::string& why) {
  Fields f(content);
  if (!f.str(out.profile) || !f.str(out.library)) return bad(why, "malformed Header record");
  return Parse::kOk;
}

Parse parse_schema(Bytes content, Schema& out, std::string& why) {
  Fields f(content);
  if (!f.u16(out.id) || !f.str(out.name) || !f.str(out.encoding) || !f.bytes32(out.data)) {
    return bad(why, "malformed Schema record");
  }
  if (out.id == 0) return bad(why, "Schema record with the reserved id 0");
  return Parse::kOk;
}

Parse parse_channel(Bytes content, Channel& out, std::string& why) {
  Fields f(content);
  if (!f.u16(out.id) || !f.u16(out.schema_id) || !f.str(out.topic) || !f.str(out.message_encoding) ||
      !f.skip32()) {
    return bad(why, "malformed Channel record");
  }
  return Parse::kOk;
}

Parse parse_message(Bytes content, Message& out, std::string& why) {
  Fields f(content);
  if (!f.u16(out.channel_id) || !f.u32(out.sequence) || !f.u64(out.log_time_ns) || !f.u64(out.publish_time_ns)) {
    return bad(why, "malformed Message record");
  }
  out.data = f.rest();
  return Parse::kOk;
}

Parse parse_chunk(Bytes content, Chunk& out, std::string& why) {
  Fields f(content);
  if (!f.u64(out.message_start_time_ns) || !f.u64(out.message_end_time_ns) || !f.u64(out.uncompressed_size) ||
      !f.u32(out.uncompressed_crc) || !f.str(out.compression) || !f.bytes64(out.records)) {
    return bad(why, "malformed Chunk record");
  }
  return Parse::kOk;
}

Parse parse_data_end(Bytes content, std::uint32_t& data_section_crc, std::string& why) {
  Fields f(content);
  if (!f.u32(data_section_crc)) return bad(why, "malformed DataEnd record");
  return Parse::kOk;
}

Parse parse_footer(Bytes content, Footer& out, std::string& why) {
  Fields f(content);
  if (!f.u64(out.summary_start) || !f.u64(out.summary_offset_start) || !f.u32(out.summary_crc)) {
    return bad(why, "malformed Footer record");
  }
  return Parse::kOk;
}

std::uint32_t crc32(Bytes bytes, std::uint32_t crc) noexcept {
  static const CrcTable table;
  std::uint32_t c = ~crc;
  for (const std::uint8_t b : bytes) c = table.t[(c ^ b) & 0xFFu] ^ (c >> 8);
  return ~c;
}

bool decompress_chunk(const Chunk& chunk, std::vector<std::uint8_t>& out, std::string& why) {
  if (chunk.uncompressed_size > kMaxChunkBytes) {
    why = "chunk uncompressed_size " + std::to_string(chunk.uncompressed_size) + " exceeds the " +
          std::to_string(kMaxChunkBytes >> 20) + " MiB limit";
    return false;
  }
  const auto n = static_cast<std::size_t>(chunk.uncompressed_size);
  out.resize(n);
  if (chunk.compression.empty()) {
    if (chunk.records.size() != n) {
      why = "uncompressed chunk holds " + std::to_string(chunk.records.size()) + " bytes, uncompressed_size says " +
            std::to_string(n);
      return false;
    }
    if (n > 0) std::memcpy(out.data(), chunk.records.data(), n);
  } else if (chunk.compression == "zstd") {
    const unsigned long long frame = ZSTD_getFrameContentSize(chunk.records.data(), chunk.records.size());
    if (frame == ZSTD_CONTENTSIZE_ERROR) {
      why = "zstd chunk: not a zstd frame";
      return false;
    }
    if (frame != ZSTD_CONTENTSIZE_UNKNOWN && frame != n) {
      why = "zstd chunk: frame holds " + std::to_string(frame) + " bytes, uncompressed_size says " + std::to_string(n);
      return false;
    }
    const std::size_t got = ZSTD_decompress(out.data(), n, chunk.records.data(), chunk.records.size());
    if (ZSTD_isError(got) != 0u) {
      why = std::string("zstd chunk: ") + ZSTD_getErrorName(got);
      return false;
    }
    if (got != n) {
      why = "zstd chunk: inflated to " + std::to_string(got) + " bytes, uncompressed_size says " + std::to_string(n);
      return false;
    }
  } else if (chunk.compression == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)) != 0u) {
      why = "lz4 chunk: no decompression context";
      return false;
    }
    std::size_t in_pos = 0;
    std::size_t out_pos = 0;
    std::size_t hint = 1;
    while (hint != 0 && in_pos < chunk.records.size()) {
      std::size_t in_n = chunk.records.size() - in_pos;
      std::size_t out_n = n - out_pos;
      hint = LZ4F_decompress(ctx, out.data() + out_pos, &out_n, chunk.records.data() + in_pos, &in_n, nullptr);
      if (LZ4F_isError(hint) != 0u) {
        why = std::string("lz4 chunk: ") + LZ4F_getErrorName(hint);
        LZ4F_freeDecompressionContext(ctx);
        return false;
      }
      in_pos += in_n;
      out_pos += out_n;
      if (in_n == 0 && out_n == 0) break;  // no progress: output full or input exhausted
    }
    LZ4F_freeDecompressionContext(ctx);
    if (hint != 0) {
      why = out_pos == n ? "lz4 chunk: more data than uncompressed_size" : "lz4 chunk: stream ends early";
      return false;
    }
    if (out_pos != n) {
      why = "lz4 chunk: inflated to " + std::to_string(out_pos) + " bytes, uncompressed_size says " +
            std::to_string(n);
      return false;
    }
  } else {
    why = "chunk compression '" + std::string(chunk.compression) + "' is not supported (only none, lz4, zstd)";
    return false;
  }
  if (chunk.uncompressed_crc != 0) {
    const std::uint32_t c = crc32(Bytes(out.data(), n));
    if (c != chunk.uncompressed_crc) {
      why = "chunk CRC mismatch (stored " + hex32(chunk.uncompressed_crc) + ", computed " + hex32(c) + ")";
      return false;
    }
  }
  return true;
}

// ---------------------------------------------------------------------------
// McapReader
// ---------------------------------------------------------------------------

McapReader::McapReader(const std::string& path) : path_(path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw BagError(BagErrc::kOpen, path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw BagError(BagErrc::kOpen, path + ": not a regular file");
  }
  size_ = static_cast<std::uint64_t>(st.st_size);
  if (size_ > 0) {
    void* m = ::mmap(nullptr, static_cast<std::size_t>(size_), PROT_READ, MAP_PRIVATE, fd, 0);
    if (m == MAP_FAILED) {
      const int e = errno;
      ::close(fd);
      throw BagError(BagErrc::kOpen, path + ": cannot map: " + std::strerror(e));
    }
    data_ = static_cast<const std::uint8_t*>(m);
    mapped_ = true;
  }
  ::close(fd);
  try {
    open();
  } catch (...) {
    if (mapped_) ::munmap(const_cast<std::uint8_t*>(data_), static_cast<std::size_t>(size_));
    throw;
  }
}

McapReader::McapReader(const std::string& name, Bytes bytes)
    : path_(name), data_(bytes.data()), size_(bytes.size()) {
  open();
}

void McapReader::open() {
  const Bytes all(data_, static_cast<std::size_t>(size_));
  if (size_ < kMagic.size() || std::memcmp(data_, kMagic.data(), kMagic.size()) != 0) {
    if (size_ >= 6 && std::memcmp(data_ + 1, "MCAP", 4) == 0) {
      fail(BagErrc::kUnsupported, 0, "MCAP major version '" + std::string(1, static_cast<char>(data_[5])) +
                                         "' is not supported (only 0)");
    }
    fail(BagErrc::kFormat, 0, "not an MCAP file (bad magic)");
  }
  RecordView r;
  std::size_t n = 0;
  std::string why;
  Header h;
  if (split_record(all.subspan(kMagic.size()), r, n) != Parse::kOk) {
    fail(BagErrc::kTruncated, kMagic.size(), "file ends inside the Header record");
  }
  if (r.op != static_cast<std::uint8_t>(Op::kHeader)) fail(BagErrc::kFormat, kMagic.size(), "first record is not a Header");
  if (parse_header(r.content, h, why) != Parse::kOk) fail(BagErrc::kCorrupt, kMagic.size(), why);
  profile_ = std::string(h.profile);
  header_end_ = kMagic.size() + n;
  pos_ = header_end_;

  // Footer: the 29 bytes before the trailing magic.
  constexpr std::uint64_t kFooterRecord = 9 + 20;
  if (size_ < header_end_ + kFooterRecord + kMagic.size() ||
      std::memcmp(data_ + size_ - kMagic.size(), kMagic.data(), kMagic.size()) != 0) {
    fail(BagErrc::kTruncated, size_, "no trailing magic: the file is cut short (recording interrupted?)");
  }
  const std::uint64_t footer_at = size_ - kMagic.size() - kFooterRecord;
  if (split_record(all.subspan(static_cast<std::size_t>(footer_at)), r, n) != Parse::kOk ||
      r.op != static_cast<std::uint8_t>(Op::kFooter) || r.content.size() != 20) {
    fail(BagErrc::kCorrupt, footer_at, "no Footer record before the trailing magic");
  }
  Footer f;
  if (parse_footer(r.content, f, why) != Parse::kOk) fail(BagErrc::kCorrupt, footer_at, why);
  if (f.summary_crc != 0) {
    std::uint64_t start = footer_at;
    if (f.summary_start != 0) {
      start = f.summary_start;
    } else if (f.summary_offset_start != 0) {
      start = f.summary_offset_start;
    }
    if (start > footer_at || start < header_end_) fail(BagErrc::kCorrupt, footer_at, "Footer summary_start out of range");
    // From the summary start through the footer's summary_offset_start field.
    const std::uint32_t c =
        crc32(all.subspan(static_cast<std::size_t>(start), static_cast<std::size_t>(footer_at + 9 + 16 - start)));
    if (c != f.summary_crc) {
      fail(BagErrc::kCorrupt, footer_at,
           "summary CRC mismatch (stored " + hex32(f.summary_crc) + ", computed " + hex32(c) + ")");
    }
  }
}

McapReader::~McapReader() {
  if (mapped_) ::munmap(const_cast<std::uint8_t*>(data_), static_cast<std::size_t>(size_));
}

void McapReader::fail(BagErrc code, std::uint64_t offset, const std::string& what) const {
  throw BagError(code, path_ + ": offset " + std::to_string(offset) + ": " + what);
}

void McapReader::check_data_crc(std::uint64_t data_end_offset, std::uint32_t stored) const {
  if (stored == 0) return;
  // The reference writers include the leading magic and the Header; accept a
  // CRC over the records only as well.
  const Bytes all(data_, static_cast<std::size_t>(data_end_offset));
  const std::uint32_t from_start = crc32(all);
  if (from_start == stored) return;
  const std::uint32_t from_header = crc32(all.subspan(kMagic.size()));
  if (from_header == stored) return;
  fail(BagErrc::kCorrupt, data_end_offset,
       "data section CRC mismatch (stored " + hex32(stored) + ", computed " + hex32(from_start) + ")");
}

bool McapReader::handle(const RecordView& r, std::uint64_t offset, bool in_chunk, MessageView& out) {
  std::string why;
  const auto op = static_cast<Op>(r.op);
  const char* where = in_chunk ? " (in the chunk)" : "";
  switch (op) {
    case Op::kSchema: {
      Schema s;
      if (parse_schema(r.content, s, why) != Parse::kOk) fail(BagErrc::kCorrupt, offset, why + where);
      schemas_[s.id] = {std::string(s.name), std::string(s.encoding)};
      return false;
    }
    case Op::kChannel: {
      Channel c;
      if (parse_channel(r.content, c, why) != Parse::kOk) fail(BagErrc::kCorrupt, offset, why + where);
      if (channels_.count(c.id) != 0) return false;  // repeated in each chunk
      ChannelInfo info;
      info.id = c.id;
      info.topic = std::string(c.topic);
      info.message_encoding = std::string(c.message_encoding);
      if (c.schema_id != 0) {
        const auto it = schemas_.find(c.schema_id);
        if (it == schemas_.end()) {
          fail(BagErrc::kCorrupt, offset,
               "channel " + std::to_string(c.id) + " (" + info.topic + ") refers to unknown schema " +
                   std::to_string(c.schema_id));
        }
        info.schema_name = it->second.first;
        info.schema_encoding = it->second.second;
      }
      channels_.emplace(c.id, std::move(info));
      return false;
    }
    case Op::kMessage: {
      Message m;
      if (parse_message(r.content, m, why) != Parse::kOk) fail(BagErrc::kCorrupt, offset, why + where);
      const auto it = channels_.find(m.channel_id);
      if (it == channels_.end()) {
        fail(BagErrc::kCorrupt, offset, "message on unknown channel " + std::to_string(m.channel_id) + where);
      }
      out.channel = &it->second;
      out.log_time_ns = m.log_time_ns;
      out.publish_time_ns = m.publish_time_ns;
      out.data = m.data;
      return true;
    }
    case Op::kHeader:
    case Op::kFooter:
    case Op::kChunk:
    case Op::kDataEnd:
      if (in_chunk) fail(BagErrc::kCorrupt, offset, "record opcode " + std::to_string(r.op) + " inside a chunk");
      return false;
    default:
      return false;  // indexes, attachments, metadata, statistics, unknown opcodes (spec: skip)
  }
}

bool McapReader::next(MessageView& out) {
  const Bytes all(data_, static_cast<std::size_t>(size_));
  for (;;) {
    if (chunk_size_ > 0) {
      if (chunk_pos_ >= chunk_size_) {
        chunk_size_ = 0;
        continue;
      }
      RecordView r;
      std::size_t n = 0;
      const Bytes rest = Bytes(chunk_buf_.data(), static_cast<std::size_t>(chunk_size_))
                             .subspan(static_cast<std::size_t>(chunk_pos_));
      if (split_record(rest, r, n) != Parse::kOk) {
        fail(BagErrc::kCorrupt, chunk_offset_,
             "chunk records end inside a record (at byte " + std::to_string(chunk_pos_) + " of the chunk)");
      }
      chunk_pos_ += n;
      if (handle(r, chunk_offset_, true, out)) return true;
      continue;
    }
    if (data_done_) return false;
    RecordView r;
    std::size_t n = 0;
    const std::uint64_t at = pos_;
    if (split_record(all.subspan(static_cast<std::size_t>(at)), r, n) != Parse::kOk) {
      fail(BagErrc::kTruncated, at, "the file ends inside a record (cut short?)");
    }
    pos_ += n;
    std::string why;
    switch (static_cast<Op>(r.op)) {
      case Op::kDataEnd: {
        std::uint32_t crc = 0;
        if (parse_data_end(r.content, crc, why) != Parse::kOk) fail(BagErrc::kCorrupt, at, why);
        check_data_crc(at, crc);
        data_done_ = true;
        return false;
      }
      case Op::kFooter:
        data_done_ = true;  // no DataEnd: tolerated, the footer ends the data too
        return false;
      case Op::kHeader:
        fail(BagErrc::kCorrupt, at, "a second Header record");
      case Op::kChunk: {
        Chunk c;
        if (parse_chunk(r.content, c, why) != Parse::kOk) fail(BagErrc::kCorrupt, at, why);
        if (!decompress_chunk(c, chunk_buf_, why)) {
          fail(why.find("not supported") != std::string::npos ? BagErrc::kUnsupported : BagErrc::kCorrupt, at, why);
        }
        ++chunks_[std::string(c.compression)];
        chunk_offset_ = at;
        chunk_pos_ = 0;
        chunk_size_ = c.uncompressed_size;
        continue;
      }
      default:
        if (handle(r, at, false, out)) return true;
        continue;
    }
  }
}

}  // namespace agriloc::bag::mcap
