#pragma once
// The one error type of agriloc_io.
//
// Everything in agriloc_io runs at start-up or in offline tools (map loading,
// log replay, trajectory files), so failures are exceptions. The message always
// names the source: "FILE: reason" or "FILE:LINE: reason". Data faults inside a
// log that the reader can skip (a malformed CARMEN line) are not exceptions:
// they are counted and kept as diagnostics (see carmen.hpp).

#include <stdexcept>
#include <string>

namespace agriloc::io {

class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// "FILE: what" (line <= 0) or "FILE:LINE: what".
[[nodiscard]] std::string source_message(const std::string& file, int line, const std::string& what);

}  // namespace agriloc::io
