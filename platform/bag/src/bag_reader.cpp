#include "agriloc/bag/bag_reader.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>

#include "agriloc/bag/mcap.hpp"
#include "storage.hpp"

namespace agriloc::bag {
namespace fs = std::filesystem;
namespace {

class McapStorage final : public StorageReader {
 public:
  explicit McapStorage(const std::string& path) : reader_(path) {}
  bool next(StorageMessage& out) override {
    mcap::MessageView m;
    if (!reader_.next(m)) return false;
    out.topic_key = m.channel->id;
    out.topic = m.channel->topic;
    out.type = m.channel->schema_name;
    out.format = m.channel->message_encoding;
    out.log_time_ns = static_cast<std::int64_t>(m.log_time_ns);
    out.data = m.data;
    return true;
  }
  [[nodiscard]] const std::string& path() const noexcept override { return reader_.path(); }

 private:
  mcap::McapReader reader_;
};

bool starts_with(const std::string& path, const char* magic, std::size_t n) {
  std::ifstream f(path, std::ios::binary);
  std::string head(n, '\0');
  f.read(head.data(), static_cast<std::streamsize>(n));
  return f.gcount() == static_cast<std::streamsize>(n) && std::memcmp(head.data(), magic, n) == 0;
}

constexpr char kSqliteMagic[] = "SQLite format 3";  // 16 bytes with the NUL

/// Storage id of one file: by extension, else by its first bytes.
std::string storage_of_file(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".mcap") return "mcap";
  if (ext == ".db3") return "sqlite3";
  if (starts_with(path, reinterpret_cast<const char*>(mcap::kMagic.data()), 5)) return "mcap";
  if (starts_with(path, kSqliteMagic, sizeof kSqliteMagic)) return "sqlite3";
  throw BagError(BagErrc::kFormat, path + ": not a rosbag2 bag (expected a folder with metadata.yaml, a .mcap or a .db3 file)");
}

std::string metadata_error(const std::string& file, const std::string& what) { return file + ": " + what; }

}  // namespace

BagReader::BagReader(const std::string& path) : path_(path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw BagError(BagErrc::kOpen, path + ": no such file or directory");
  if (fs::is_directory(st)) {
    const fs::path meta = fs::path(path) / "metadata.yaml";
    if (fs::exists(meta)) {
      const std::string mpath = meta.string();
      YAML::Node info;
      try {
        info = YAML::LoadFile(mpath)["rosbag2_bagfile_information"];
      } catch (const YAML::Exception& e) {
        throw BagError(BagErrc::kMetadata, metadata_error(mpath, std::string("not valid YAML: ") + e.what()));
      }
      if (!info || !info.IsMap()) {
        throw BagError(BagErrc::kMetadata, metadata_error(mpath, "no rosbag2_bagfile_information map"));
      }
      try {
        storage_id_ = info["storage_identifier"] ? info["storage_identifier"].as<std::string>() : "";
        const std::string mode = info["compression_mode"] ? info["compression_mode"].as<std::string>() : "";
        const std::string format = info["compression_format"] ? info["compression_format"].as<std::string>() : "";
        if (!mode.empty() && mode != "NONE") {
          throw BagError(BagErrc::kUnsupported,
                         metadata_error(mpath, "rosbag2 compression_mode '" + mode + "' (" + format +
                                                   ") is not supported: decompress the bag first "
                                                   "(ros2 bag convert), or record with MCAP chunk compression"));
        }
        const YAML::Node files = info["relative_file_paths"];
        if (!files || !files.IsSequence() || files.size() == 0) {
          throw BagError(BagErrc::kMetadata, metadata_error(mpath, "relative_file_paths is missing or empty"));
        }
        for (const auto& f : files) files_.push_back((fs::path(path) / f.as<std::string>()).string());
        if (info["message_count"]) metadata_count_ = info["message_count"].as<std::uint64_t>();
      } catch (const YAML::Exception& e) {
        throw BagError(BagErrc::kMetadata, metadata_error(mpath, std::string("bad field: ") + e.what()));
      }
      if (storage_id_ != "mcap" && storage_id_ != "sqlite3") {
        throw BagError(BagErrc::kUnsupported, metadata_error(mpath, "storage_identifier '" + storage_id_ +
                                                                      "' is not supported (mcap, sqlite3)"));
      }
      for (const auto& f : files_) {
        if (!fs::is_regular_file(f, ec)) {
          throw BagError(BagErrc::kOpen, metadata_error(mpath, "lists " + f + ", which does not exist"));
        }
      }
    } else {
      // No metadata (a bag copied without it): its storage files, sorted.
      for (const auto& e : fs::directory_iterator(path, ec)) {
        const std::string ext = e.path().extension().string();
        if (e.is_regular_file() && (ext == ".mcap" || ext == ".db3")) files_.push_back(e.path().string());
      }
      std::sort(files_.begin(), files_.end());
      if (files_.empty()) {
        throw BagError(BagErrc::kFormat, path + ": not a rosbag2 bag (no metadata.yaml, no .mcap or .db3 file)");
      }
      storage_id_ = storage_of_file(files_.front());
      for (const auto& f : files_) {
        if (storage_of_file(f) != storage_id_) {
          throw BagError(BagErrc::kFormat, path + ": mixes mcap and sqlite3 files and has no metadata.yaml");
        }
      }
    }
  } else {
    if (!fs::is_regular_file(st)) throw BagError(BagErrc::kOpen, path + ": not a regular file or directory");
    storage_id_ = storage_of_file(path);
    files_.push_back(path);
  }
  for (const auto& f : files_) bytes_ += static_cast<std::uint64_t>(fs::file_size(f, ec));
  open_file(0);
}

BagReader::~BagReader() = default;

void BagReader::open_file(std::size_t i) {
  file_ = i;
  keys_.clear();
  storage_.reset();
  storage_ = storage_id_ == "mcap" ? open_mcap(files_[i]) : open_sqlite(files_[i]);
}

const std::string& BagReader::current_file() const noexcept { return storage_->path(); }

std::optional<std::size_t> BagReader::find_topic(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < topics_.size(); ++i) {
    if (topics_[i].name == name) return i;
  }
  return std::nullopt;
}

std::size_t BagReader::topic_index(std::string_view name, std::string_view type, std::string_view format) {
  for (std::size_t i = 0; i < topics_.size(); ++i) {
    if (topics_[i].name == name && topics_[i].type == type) return i;
  }
  topics_.push_back({std::string(name), std::string(type), std::string(format)});
  return topics_.size() - 1;
}

bool BagReader::next(BagMessage& out) {
  for (;;) {
    StorageMessage m;
    if (storage_->next(m)) {
      std::size_t idx = std::numeric_limits<std::size_t>::max();
      for (const auto& [k, v] : keys_) {
        if (k == m.topic_key) idx = v;
      }
      if (idx == std::numeric_limits<std::size_t>::max()) {
        idx = topic_index(m.topic, m.type, m.format);
        keys_.emplace_back(m.topic_key, idx);
      }
      out.topic = idx;
      out.log_time_ns = m.log_time_ns;
      out.data = m.data;
      return true;
    }
    if (file_ + 1 >= files_.size()) return false;
    open_file(file_ + 1);
  }
}

std::unique_ptr<StorageReader> open_mcap(const std::string& path) { return std::make_unique<McapStorage>(path); }

BagSummary summarize(const std::string& path) {
  BagReader bag(path);
  BagSummary s;
  s.storage_id = bag.storage_id();
  s.files = bag.files();
  s.bytes = bag.bytes();
  std::vector<std::uint64_t> counts;
  BagMessage m;
  while (bag.next(m)) {
    if (m.topic >= counts.size()) counts.resize(m.topic + 1, 0);
    ++counts[m.topic];
    if (s.messages == 0 || m.log_time_ns < s.start_ns) s.start_ns = m.log_time_ns;
    if (s.messages == 0 || m.log_time_ns > s.end_ns) s.end_ns = m.log_time_ns;
    ++s.messages;
  }
  for (std::size_t i = 0; i < bag.topics().size(); ++i) {
    s.topics.push_back({bag.topics()[i], i < counts.size() ? counts[i] : 0});
  }
  if (bag.metadata_message_count() && *bag.metadata_message_count() != s.messages) {
    s.metadata_disagrees = bag.metadata_message_count();
  }
  return s;
}

namespace {

std::string human_bytes(std::uint64_t b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double v = static_cast<double>(b);
  int u = 0;
  while (v >= 1024.0 && u < 4) {
    v /= 1024.0;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", v, units[u]);
  return buf;
}

std::string stamp_text(StampNs t) {
  const std::time_t sec = static_cast<std::time_t>(t / kNsPerSecond);
  const auto nsec = static_cast<long long>(t % kNsPerSecond);
  std::tm tm{};
  gmtime_r(&sec, &tm);
  char date[64];
  std::strftime(date, sizeof date, "%b %e %Y %H:%M:%S", &tm);
  char buf[128];
  std::snprintf(buf, sizeof buf, "%s.%09lld UTC (%lld.%09lld)", date, nsec, static_cast<long long>(sec), nsec);
  return buf;
}

}  // namespace

std::string format_summary(const BagSummary& s) {
  std::string out;
  char buf[512];
  auto line = [&](const char* label, const std::string& value) {
    std::snprintf(buf, sizeof buf, "%-19s%s\n", label, value.c_str());
    out += buf;
  };
  std::string files;
  for (std::size_t i = 0; i < s.files.size(); ++i) {
    if (i > 0) files += "\n                   ";
    files += fs::path(s.files[i]).filename().string();
  }
  line("Files:", files);
  line("Bag size:", human_bytes(s.bytes));
  line("Storage id:", s.storage_id);
  const StampNs d = s.messages > 0 ? s.end_ns - s.start_ns : 0;
  std::snprintf(buf, sizeof buf, "%lld.%09llds", static_cast<long long>(d / kNsPerSecond),
                static_cast<long long>(d % kNsPerSecond));
  line("Duration:", buf);
  if (s.messages > 0) {
    line("Start:", stamp_text(s.start_ns));
    line("End:", stamp_text(s.end_ns));
  }
  line("Messages:", std::to_string(s.messages));
  std::string topics;
  for (std::size_t i = 0; i < s.topics.size(); ++i) {
    const auto& t = s.topics[i];
    if (i > 0) topics += "\n                   ";
    topics += "Topic: " + t.info.name + " | Type: " + t.info.type + " | Count: " + std::to_string(t.count) +
              " | Serialization Format: " + t.info.serialization_format;
  }
  line("Topic information:", topics);
  if (s.metadata_disagrees) {
    out += "Note: metadata.yaml lists " + std::to_string(*s.metadata_disagrees) + " messages; the files hold " +
           std::to_string(s.messages) + " (counts above are from the files)\n";
  }
  return out;
}

}  // namespace agriloc::bag
