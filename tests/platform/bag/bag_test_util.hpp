#pragma once
// Builders for the bag tests: CDR payloads (either byte order) and MCAP files,
// written from the specifications independently of the reader under test.

#include <lz4frame.h>
#include <zstd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/bag/cdr.hpp"
#include "agriloc/bag/mcap.hpp"

namespace agriloc::bag::test {

using Buf = std::vector<std::uint8_t>;

/// XCDR1 writer: encapsulation header, then aligned primitives.
class CdrWriter {
 public:
  explicit CdrWriter(bool little = true) : little_(little) {
    out_ = {0x00, static_cast<std::uint8_t>(little ? 0x01 : 0x00), 0x00, 0x00};
  }
  template <typename T>
  void put(T v) {
    while ((out_.size() - 4) % sizeof(T) != 0) out_.push_back(0xAB);  // padding value is irrelevant
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (!little_) {
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    }
    out_.insert(out_.end(), b, b + sizeof(T));
  }
  void str(std::string_view s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size() + 1));
    out_.insert(out_.end(), s.begin(), s.end());
    out_.push_back(0);
  }
  void header(std::int32_t sec, std::uint32_t nsec, std::string_view frame) {
    put<std::int32_t>(sec);
    put<std::uint32_t>(nsec);
    str(frame);
  }
  void vec3(double x, double y, double z) {
    put(x);
    put(y);
    put(z);
  }
  void quat(const cdr::Quaternion& q) {
    put(q.x);
    put(q.y);
    put(q.z);
    put(q.w);
  }
  Buf& bytes() { return out_; }

 private:
  bool little_;
  Buf out_;
};

inline Buf laser_scan_cdr(bool little, std::int32_t sec, std::uint32_t nsec, std::string_view frame,
                          float angle_min, float angle_inc, float range_max, const std::vector<float>& ranges,
                          const std::vector<float>& intensities = {}) {
  CdrWriter w(little);
  w.header(sec, nsec, frame);
  w.put(angle_min);
  w.put(angle_min + angle_inc * static_cast<float>(ranges.empty() ? 0 : ranges.size() - 1));
  w.put(angle_inc);
  w.put(0.0F);  // time_increment
  w.put(0.025F);  // scan_time
  w.put(0.1F);  // range_min
  w.put(range_max);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(ranges.size()));
  for (float r : ranges) w.put(r);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(intensities.size()));
  for (float r : intensities) w.put(r);
  return w.bytes();
}

inline cdr::Quaternion yaw_quat(double yaw) { return {0.0, 0.0, std::sin(yaw / 2), std::cos(yaw / 2)}; }

inline Buf odometry_cdr(bool little, std::int32_t sec, std::uint32_t nsec, std::string_view frame,
                        std::string_view child, double x, double y, double yaw, double vx = 0.0, double wz = 0.0) {
  CdrWriter w(little);
  w.header(sec, nsec, frame);
  w.str(child);
  w.vec3(x, y, 0.0);
  w.quat(yaw_quat(yaw));
  for (int i = 0; i < 36; ++i) w.put(i == 0 ? 0.01 : 0.0);
  w.vec3(vx, 0.0, 0.0);
  w.vec3(0.0, 0.0, wz);
  for (int i = 0; i < 36; ++i) w.put(0.0);
  return w.bytes();
}

struct Tf {
  std::int32_t sec{0};
  std::uint32_t nsec{0};
  std::string parent, child;
  double x{0}, y{0}, z{0};
  cdr::Quaternion q{};
};

inline Buf tf_cdr(bool little, const std::vector<Tf>& tfs) {
  CdrWriter w(little);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(tfs.size()));
  for (const Tf& t : tfs) {
    w.header(t.sec, t.nsec, t.parent);
    w.str(t.child);
    w.vec3(t.x, t.y, t.z);
    w.quat(t.q);
  }
  return w.bytes();
}

// ---------------------------------------------------------------------------
// MCAP
// ---------------------------------------------------------------------------

inline void le(Buf& b, std::uint64_t v, int n) {
  for (int i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
inline void lstr(Buf& b, std::string_view s) {
  le(b, s.size(), 4);
  b.insert(b.end(), s.begin(), s.end());
}

inline Buf record(std::uint8_t op, const Buf& content) {
  Buf r{op};
  le(r, content.size(), 8);
  r.insert(r.end(), content.begin(), content.end());
  return r;
}

inline Buf schema_rec(std::uint16_t id, std::string_view name, std::string_view text = "") {
  Buf c;
  le(c, id, 2);
  lstr(c, name);
  lstr(c, "ros2msg");
  lstr(c, text);
  return record(0x03, c);
}

inline Buf channel_rec(std::uint16_t id, std::uint16_t schema, std::string_view topic) {
  Buf c;
  le(c, id, 2);
  le(c, schema, 2);
  lstr(c, topic);
  lstr(c, "cdr");
  Buf meta;
  lstr(meta, "offered_qos_profiles");
  lstr(meta, "");
  le(c, meta.size(), 4);
  c.insert(c.end(), meta.begin(), meta.end());
  return record(0x04, c);
}

inline Buf message_rec(std::uint16_t channel, std::uint32_t seq, std::uint64_t log_time, const Buf& data) {
  Buf c;
  le(c, channel, 2);
  le(c, seq, 4);
  le(c, log_time, 8);
  le(c, log_time, 8);
  c.insert(c.end(), data.begin(), data.end());
  return record(0x05, c);
}

inline Buf compress(std::string_view how, const Buf& in) {
  if (how == "zstd") {
    Buf out(ZSTD_compressBound(in.size()));
    const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
    out.resize(n);
    return out;
  }
  if (how == "lz4") {
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = in.size();
    Buf out(LZ4F_compressFrameBound(in.size(), &prefs));
    const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
    out.resize(n);
    return out;
  }
  return in;
}

/// A chunk around `records`; with_crc stores the CRC of the uncompressed records.
inline Buf chunk_rec(std::string_view compression, const Buf& records, bool with_crc = true,
                     std::uint64_t start = 0, std::uint64_t end = 0) {
  const Buf packed = compress(compression, records);
  Buf c;
  le(c, start, 8);
  le(c, end, 8);
  le(c, records.size(), 8);
  le(c, with_crc ? mcap::crc32(records) : 0u, 4);
  lstr(c, compression);
  le(c, packed.size(), 8);
  c.insert(c.end(), packed.begin(), packed.end());
  return record(0x06, c);
}

/// Assembles magic, Header, the data records, DataEnd (CRC from the file
/// start if data_crc), an optional summary (the given records), Footer (with
/// its CRC if summary_crc), magic.
inline Buf mcap_file(const std::vector<Buf>& data, bool data_crc = true, const std::vector<Buf>& summary = {},
                     bool summary_crc = true) {
  Buf f(mcap::kMagic.begin(), mcap::kMagic.end());
  Buf h;
  lstr(h, "ros2");
  lstr(h, "agriloc-test");
  const Buf hr = record(0x01, h);
  f.insert(f.end(), hr.begin(), hr.end());
  for (const Buf& r : data) f.insert(f.end(), r.begin(), r.end());
  Buf de;
  le(de, data_crc ? mcap::crc32(f) : 0u, 4);
  const Buf der = record(0x0F, de);
  f.insert(f.end(), der.begin(), der.end());
  const std::uint64_t summary_start = summary.empty() ? 0 : f.size();
  for (const Buf& r : summary) f.insert(f.end(), r.begin(), r.end());
  const std::size_t footer_at = f.size();
  Buf ft;
  le(ft, summary_start, 8);
  le(ft, 0, 8);
  f.push_back(0x02);
  le(f, 20, 8);
  f.insert(f.end(), ft.begin(), ft.end());
  const std::size_t crc_from = summary.empty() ? footer_at : static_cast<std::size_t>(summary_start);
  const std::uint32_t crc =
      summary_crc ? mcap::crc32(mcap::Bytes(f.data() + crc_from, f.size() - crc_from)) : 0u;
  le(f, crc, 4);
  f.insert(f.end(), mcap::kMagic.begin(), mcap::kMagic.end());
  return f;
}

}  // namespace agriloc::bag::test
