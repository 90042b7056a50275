// rosbag2 sqlite3 storage (.db3): tables
//   topics(id, name, type, serialization_format, offered_qos_profiles[, type_description_hash])
//   messages(id, topic_id, timestamp, data)
// read in timestamp order, ties by id (insertion order).
#include <sqlite3.h>

#include <unordered_map>

#include "agriloc/bag/bag_error.hpp"
#include "storage.hpp"

namespace agriloc::bag {
namespace {

struct TopicRow {
  std::string name, type, format;
};

class SqliteStorage final : public StorageReader {
 public:
  explicit SqliteStorage(const std::string& path) : path_(path) {
    // A throwing constructor runs no destructor: release the handles here.
    try {
      open_db();
    } catch (...) {
      release();
      throw;
    }
  }
  ~SqliteStorage() override { release(); }
  SqliteStorage(const SqliteStorage&) = delete;
  SqliteStorage& operator=(const SqliteStorage&) = delete;

 private:
  void release() noexcept {
    if (stmt_ != nullptr) sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    // sqlite3_open_v2 allocates the handle even when it fails: always close it.
    if (db_ != nullptr) sqlite3_close(db_);
    db_ = nullptr;
  }

  void open_db() {
    // Read-only and without locking: a bag is not written while replayed, and
    // bags often sit in read-only folders where no journal could be created.
    if (sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, "unix-none") != SQLITE_OK) {
      fail(BagErrc::kOpen, "cannot open");
    }
    sqlite3_stmt* t = prepare("SELECT id, name, type, serialization_format FROM topics", BagErrc::kFormat);
    int rc = 0;
    while ((rc = sqlite3_step(t)) == SQLITE_ROW) {
      TopicRow row{text(t, 1), text(t, 2), text(t, 3)};
      topics_.emplace(sqlite3_column_int64(t, 0), std::move(row));
    }
    if (rc != SQLITE_DONE) {
      sqlite3_finalize(t);
      fail(BagErrc::kCorrupt, "reading table topics");
    }
    sqlite3_finalize(t);
    stmt_ = prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id", BagErrc::kFormat);
  }

 public:
  bool next(StorageMessage& out) override {
    if (done_) return false;
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_DONE) {
      done_ = true;
      return false;
    }
    if (rc != SQLITE_ROW) fail(BagErrc::kCorrupt, "reading table messages (row " + std::to_string(row_ + 1) + ")");
    ++row_;
    const sqlite3_int64 id = sqlite3_column_int64(stmt_, 0);
    const auto it = topics_.find(id);
    if (it == topics_.end()) {
      fail(BagErrc::kCorrupt, "message row " + std::to_string(row_) + " refers to unknown topic id " +
                                  std::to_string(id));
    }
    out.topic_key = static_cast<std::uint64_t>(id);
    out.topic = it->second.name;
    out.type = it->second.type;
    out.format = it->second.format;
    out.log_time_ns = sqlite3_column_int64(stmt_, 1);
    const void* blob = sqlite3_column_blob(stmt_, 2);
    const int n = sqlite3_column_bytes(stmt_, 2);
    out.data = {static_cast<const std::uint8_t*>(blob), blob == nullptr ? 0u : static_cast<std::size_t>(n)};
    return true;
  }
  [[nodiscard]] const std::string& path() const noexcept override { return path_; }

 private:
  [[noreturn]] void fail(BagErrc code, const std::string& what) const {
    std::string msg = path_ + ": " + what;
    if (db_ != nullptr) msg += std::string(": ") + sqlite3_errmsg(db_);
    if (code == BagErrc::kFormat) msg += " (not a rosbag2 sqlite3 bag?)";
    throw BagError(code, msg);
  }
  sqlite3_stmt* prepare(const char* sql, BagErrc code) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql, -1, &s, nullptr) != SQLITE_OK) fail(code, "cannot query");
    return s;
  }
  static std::string text(sqlite3_stmt* s, int col) {
    const unsigned char* p = sqlite3_column_text(s, col);
    return p == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(p));
  }

  std::string path_;
  sqlite3* db_{nullptr};
  sqlite3_stmt* stmt_{nullptr};
  std::unordered_map<sqlite3_int64, TopicRow> topics_;
  std::int64_t row_{0};
  bool done_{false};
};

}  // namespace

std::unique_ptr<StorageReader> open_sqlite(const std::string& path) { return std::make_unique<SqliteStorage>(path); }

}  // namespace agriloc::bag
