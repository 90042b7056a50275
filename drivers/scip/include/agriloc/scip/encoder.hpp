#pragma once
// SCIP 2.0 reply encoder: the exact bytes a sensor sends (spec 1.2 - 1.6).
//
// Used by the fake sensor and by tests to build byte streams. Writes into a
// caller-owned buffer; never allocates. If the buffer is too small the writer
// stops writing and overflowed() turns true (the content is then unusable).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace agriloc::scip {

class ReplyWriter {
 public:
  explicit ReplyWriter(std::span<char> buffer) noexcept : buf_(buffer) {}

  /// Raw bytes, no terminator.
  void raw(std::string_view s) noexcept;
  /// `text` + LF (the echo, or an empty line when text is empty).
  void line(std::string_view text) noexcept;
  /// Two status chars + checksum + LF ("00P\n").
  void status(std::string_view code2) noexcept;
  /// "KEY:value;sum\n". The checksum excludes the ';' (UTM-30LX behaviour)
  /// unless `sum_includes_semicolon`.
  void info(std::string_view key, std::string_view value, bool sum_includes_semicolon = false) noexcept;
  /// A 4-char encoded 24-bit time + checksum + LF (timestamp or TM1 line).
  void time(std::uint32_t time_ms) noexcept;
  /// Values (each `width` chars) cut into 64-char blocks, each + sum + LF.
  /// With `intensity` non-empty, each step is range then intensity (ME/GE).
  /// Does not write the final empty line.
  void data(std::span<const std::uint32_t> ranges, std::span<const std::uint32_t> intensity,
            int width) noexcept;

  [[nodiscard]] std::size_t size() const noexcept { return pos_; }
  [[nodiscard]] bool overflowed() const noexcept { return overflow_; }
  [[nodiscard]] std::string_view view() const noexcept { return {buf_.data(), pos_}; }
  void clear() noexcept {
    pos_ = 0;
    overflow_ = false;
  }

 private:
  void put(char c) noexcept {
    if (pos_ < buf_.size()) {
      buf_[pos_++] = c;
    } else {
      overflow_ = true;
    }
  }
  std::span<char> buf_;
  std::size_t pos_{0};
  bool overflow_{false};
};

}  // namespace agriloc::scip
