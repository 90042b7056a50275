#pragma once
// Internal: one storage file behind BagReader.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace agriloc::bag {

struct StorageMessage {
  std::uint64_t topic_key{0};  ///< stable per file (MCAP channel id, sqlite topic id)
  std::string_view topic;
  std::string_view type;
  std::string_view format;
  std::int64_t log_time_ns{0};
  std::span<const std::uint8_t> data{};
};

class StorageReader {
 public:
  virtual ~StorageReader() = default;
  /// Next message; false at the end. Throws BagError.
  virtual bool next(StorageMessage& out) = 0;
  [[nodiscard]] virtual const std::string& path() const noexcept = 0;
};

[[nodiscard]] std::unique_ptr<StorageReader> open_mcap(const std::string& path);
[[nodiscard]] std::unique_ptr<StorageReader> open_sqlite(const std::string& path);

}  // namespace agriloc::bag
