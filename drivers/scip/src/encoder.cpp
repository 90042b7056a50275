#include "agriloc/scip/encoder.hpp"

#include "agriloc/scip/encoding.hpp"

namespace agriloc::scip {

void ReplyWriter::raw(std::string_view s) noexcept {
  for (const char c : s) put(c);
}

void ReplyWriter::line(std::string_view text) noexcept {
  raw(text);
  put('\n');
}

void ReplyWriter::status(std::string_view code2) noexcept {
  raw(code2);
  put(checksum(code2));
  put('\n');
}

void ReplyWriter::info(std::string_view key, std::string_view value, bool sum_includes_semicolon) noexcept {
  const std::size_t start = pos_;
  raw(key);
  put(':');
  raw(value);
  if (overflow_) return;
  const std::string_view body(buf_.data() + start, pos_ - start);
  char sum = checksum(body);
  put(';');
  if (sum_includes_semicolon) sum = checksum({buf_.data() + start, body.size() + 1});
  put(sum);
  put('\n');
}

void ReplyWriter::time(std::uint32_t time_ms) noexcept {
  char t[4];
  encode(time_ms & 0xFFFFFFu, 4, t);
  const std::string_view s(t, 4);
  raw(s);
  put(checksum(s));
  put('\n');
}

void ReplyWriter::data(std::span<const std::uint32_t> ranges, std::span<const std::uint32_t> intensity,
                       int width) noexcept {
  unsigned sum = 0;
  int in_block = 0;
  char v[4];
  auto emit = [&](std::uint32_t value) noexcept {
    encode(value, width, v);
    for (int k = 0; k < width; ++k) {
      put(v[k]);
      sum += static_cast<unsigned char>(v[k]);
      if (++in_block == 64) {
        put(static_cast<char>((sum & 0x3Fu) + 0x30u));
        put('\n');
        sum = 0;
        in_block = 0;
      }
    }
  };
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    emit(ranges[i]);
    if (!intensity.empty()) emit(i < intensity.size() ? intensity[i] : 0u);
  }
  if (in_block != 0) {
    put(static_cast<char>((sum & 0x3Fu) + 0x30u));
    put('\n');
  }
}

}  // namespace agriloc::scip
