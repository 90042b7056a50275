#pragma once
// The one error type of agriloc_bag.
//
// Reading a bag is offline or start-up work (replay, `agriloc bag info`), so a
// file that cannot be read is an exception. Its message is one line that names
// the file and, where it helps, the byte offset or the topic:
//   "run.mcap: offset 1234: chunk CRC mismatch (stored 0x1a2b3c4d, computed 0x...)"
// The pure parsers (mcap.hpp record splitting, cdr.hpp decoders) never throw:
// they return a status and a reason that the reader turns into a BagError.

#include <cstdint>
#include <stdexcept>
#include <string>

namespace agriloc::bag {

enum class BagErrc : std::uint8_t {
  kOpen,         ///< missing file or directory, permission, not a regular file
  kFormat,       ///< not a bag of a known storage (bad magic, not an sqlite3 database, ...)
  kTruncated,    ///< the file ends inside a record or before the footer
  kCorrupt,      ///< a malformed record, a bad CRC, a failed decompression
  kUnsupported,  ///< valid but not handled (compression, storage plugin, encoding)
  kMetadata,     ///< metadata.yaml unreadable or inconsistent
  kDecode,       ///< a message payload is not the CDR of its declared type
};

[[nodiscard]] const char* to_string(BagErrc e) noexcept;

class BagError : public std::runtime_error {
 public:
  BagError(BagErrc code, const std::string& what) : std::runtime_error(what), code_(code) {}
  [[nodiscard]] BagErrc code() const noexcept { return code_; }

 private:
  BagErrc code_;
};

}  // namespace agriloc::bag
