#pragma once
// rosbag2 bags: a folder with metadata.yaml and its storage files, or a single
// storage file. Storage "mcap" (mcap.hpp) and "sqlite3" (.db3: tables topics
// and messages, as rosbag2_storage_default_plugins writes them).
//
//   BagReader bag("recordings/run_0");       // or run_0/run_0_0.mcap, run.db3
//   BagMessage m;
//   while (bag.next(m)) { const TopicInfo& t = bag.topics()[m.topic]; ... }
//
// Messages come file by file (metadata order); within an MCAP file in file
// order (rosbag2 writes them as received), within a .db3 by timestamp. The
// message data is the serialized payload (CDR for ROS 2). Topics are merged by
// (name, type) across files and MCAP channels.
//
// Errors: the constructor and next() throw BagError with one line naming the
// file (and offset or table); nothing is printed. Files compressed by
// rosbag2's own compression_mode (file/message) are reported as unsupported.
//
// Thread rules: one thread. A BagMessage's data stays valid until next().

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/bag/bag_error.hpp"
#include "agriloc/core/time.hpp"

namespace agriloc::bag {

struct TopicInfo {
  std::string name;                  ///< "/scan"
  std::string type;                  ///< "sensor_msgs/msg/LaserScan"
  std::string serialization_format;  ///< "cdr"
};

struct BagMessage {
  std::size_t topic{0};     ///< index into BagReader::topics()
  StampNs log_time_ns{0};   ///< bag (receive) time
  std::span<const std::uint8_t> data{};
};

/// Storage of one file (implementation detail of BagReader).
class StorageReader;

class BagReader {
 public:
  /// Throws BagError (kOpen, kFormat, kMetadata, kUnsupported, ...).
  explicit BagReader(const std::string& path);
  ~BagReader();
  BagReader(const BagReader&) = delete;
  BagReader& operator=(const BagReader&) = delete;

  /// Next message; false at the end of the last file. Throws BagError.
  bool next(BagMessage& out);

  /// Topics known so far: for sqlite3 all from the start, for MCAP those whose
  /// channel has been read (all after a full pass; the summary is not trusted).
  [[nodiscard]] const std::vector<TopicInfo>& topics() const noexcept { return topics_; }
  [[nodiscard]] std::optional<std::size_t> find_topic(std::string_view name) const noexcept;
  [[nodiscard]] const std::string& storage_id() const noexcept { return storage_id_; }
  /// The storage files, in reading order.
  [[nodiscard]] const std::vector<std::string>& files() const noexcept { return files_; }
  /// Sum of the storage files' sizes [bytes].
  [[nodiscard]] std::uint64_t bytes() const noexcept { return bytes_; }
  /// The file being read ("" before the first next()).
  [[nodiscard]] const std::string& current_file() const noexcept;
  /// message_count of metadata.yaml, if the bag has one that states it.
  [[nodiscard]] std::optional<std::uint64_t> metadata_message_count() const noexcept { return metadata_count_; }

 private:
  std::size_t topic_index(std::string_view name, std::string_view type, std::string_view format);
  void open_file(std::size_t i);

  std::string path_;
  std::string storage_id_;
  std::vector<std::string> files_;
  std::uint64_t bytes_{0};
  std::optional<std::uint64_t> metadata_count_;
  std::size_t file_{0};
  std::unique_ptr<StorageReader> storage_;
  std::vector<TopicInfo> topics_;
  /// storage-local topic key -> topics_ index (reset per file)
  std::vector<std::pair<std::uint64_t, std::size_t>> keys_;
};

/// What `agriloc bag info` prints: one full pass over the bag.
struct BagSummary {
  struct Topic {
    TopicInfo info;
    std::uint64_t count{0};
  };
  std::string storage_id;
  std::vector<std::string> files;
  std::uint64_t bytes{0};
  std::uint64_t messages{0};
  StampNs start_ns{0};  ///< earliest log time (0 if empty)
  StampNs end_ns{0};    ///< latest log time
  std::vector<Topic> topics;
  /// metadata.yaml's message_count when it differs from what the files hold (a bag
  /// whose recording was cut, or a hand-edited folder).
  std::optional<std::uint64_t> metadata_disagrees;
};

/// Reads the whole bag (every record, CRC and chunk is checked). Throws BagError.
[[nodiscard]] BagSummary summarize(const std::string& path);

/// The summary in the layout of `ros2 bag info`.
[[nodiscard]] std::string format_summary(const BagSummary& s);

}  // namespace agriloc::bag
