#include "agriloc/can/replay_source.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "agriloc/can/candump_log.hpp"

namespace agriloc::can {
namespace {

class SteadyClock final : public PacingClock {
 public:
  [[nodiscard]] StampNs now_ns() const noexcept override {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  void sleep_ns(StampNs ns) noexcept override {
    if (ns > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(ns));
  }
};
SteadyClock g_steady;

}  // namespace

ReplaySource::ReplaySource(const ReplayOptions& options) : options_(options) {
  if (!(options_.speed > 0.0)) options_.speed = 1.0;
  if (options_.clock == nullptr) options_.clock = &g_steady;
}

ReplaySource::~ReplaySource() {
  if (file_ != nullptr) std::fclose(file_);
}

tl::expected<std::unique_ptr<ReplaySource>, std::string> ReplaySource::open(const ReplayOptions& options) {
  std::unique_ptr<ReplaySource> s(new ReplaySource(options));
  s->file_ = std::fopen(options.path.c_str(), "rb");
  if (s->file_ == nullptr) {
    return tl::unexpected(options.path + ": cannot open candump log: " + std::strerror(errno));
  }
  s->health_.link_up = true;
  return s;
}

void ReplaySource::report(std::string_view reason) noexcept {
  ++health_.malformed_lines;
  std::snprintf(diag_.data(), diag_.size(), "%s:%zu: %.*s", options_.path.c_str(), line_no_,
                static_cast<int>(reason.size()), reason.data());
}

ReplaySource::Next ReplaySource::next_frame(CanFrame& out) noexcept {
  while (std::fgets(line_.data(), static_cast<int>(line_.size()), file_) != nullptr) {
    ++line_no_;
    std::size_t len = std::strlen(line_.data());
    const bool complete = len > 0 && line_[len - 1] == '\n';
    if (!complete && std::feof(file_) == 0) {
      int c = 0;
      while ((c = std::fgetc(file_)) != EOF && c != '\n') {
      }
      report("line too long");
      return Next::kMalformed;
    }
    const LogLine l = parse_candump_line(std::string_view(line_.data(), len));
    if (l.kind == LogLineKind::kComment) continue;
    if (l.kind == LogLineKind::kError) {
      report(to_string(l.error));
      return Next::kMalformed;
    }
    if (!options_.iface_filter.empty() && l.iface != options_.iface_filter) {
      ++health_.skipped_lines;
      continue;
    }
    out = l.frame;
    return Next::kFrame;
  }
  return Next::kEnd;
}

tl::expected<void, CanError> ReplaySource::read(CanFrame& out, int timeout_ms) noexcept {
  if (finished_) return tl::unexpected(CanError::kEndOfLog);
  if (!have_pending_) {
    const Next n = next_frame(pending_);
    if (n == Next::kMalformed) return tl::unexpected(CanError::kMalformedLine);
    if (n == Next::kEnd) {
      finished_ = true;
      health_.link_up = false;
      return tl::unexpected(CanError::kEndOfLog);
    }
    have_pending_ = true;
  }
  if (options_.realtime) {
    if (!started_) {
      started_ = true;
      first_stamp_ns_ = pending_.stamp_ns;
      start_steady_ns_ = options_.clock->now_ns();
    }
    const double offset_ns = static_cast<double>(pending_.stamp_ns - first_stamp_ns_) / options_.speed;
    const StampNs due = start_steady_ns_ + static_cast<StampNs>(offset_ns);
    const StampNs wait = due - options_.clock->now_ns();
    const StampNs timeout_ns = static_cast<StampNs>(timeout_ms < 0 ? 0 : timeout_ms) * 1'000'000;
    if (wait > timeout_ns) {
      options_.clock->sleep_ns(timeout_ns);
      return tl::unexpected(CanError::kTimeout);
    }
    options_.clock->sleep_ns(wait);
  }
  out = pending_;
  have_pending_ = false;
  last_stamp_ns_ = out.stamp_ns;
  ++health_.frames;
  return {};
}

StampNs ReplaySource::now_ns() const noexcept {
  if (options_.realtime && started_) {
    return first_stamp_ns_ +
           static_cast<StampNs>(static_cast<double>(options_.clock->now_ns() - start_steady_ns_) * options_.speed);
  }
  return last_stamp_ns_;
}

}  // namespace agriloc::can
