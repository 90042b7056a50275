#include "agriloc/daemon/carmen_provider.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>


namespace agriloc::daemon {
namespace {
constexpr double kStepRad = 0.25 * 3.14159265358979323846 / 180.0;  // UTM-30LX angular resolution
constexpr int kFrontStep = 540;                                     // step of the laser x axis
constexpr std::uint32_t kNoObject = 1;
constexpr std::uint32_t kTooClose = 2;
constexpr std::uint32_t kError = 3;
constexpr double kMaxRangeMm = 65'533.0;

bool is_laser(const io::CarmenRecord& r) {
  return r.kind == io::CarmenKind::kFlaser || r.kind == io::CarmenKind::kRawLaser ||
         r.kind == io::CarmenKind::kRobotLaser1;
}
}  // namespace

CarmenScanProvider::CarmenScanProvider(const std::string& path, const io::LogParams& params,
                                       ServedScanQueue* served)
    : path_(path), params_(params), served_q_(served) {
  record_ = std::make_unique<io::CarmenRecord>();
  rewind();
  if (!reader_) throw std::runtime_error(path + ": cannot open CARMEN log");
}

CarmenScanProvider::~CarmenScanProvider() = default;

void CarmenScanProvider::rewind() noexcept {
  try {
    reader_ = std::make_unique<io::CarmenReader>(path_, params_);
  } catch (...) {
    reader_.reset();
  }
}

void CarmenScanProvider::to_fake_scan(const LaserScan& in, scip::FakeScan& out) noexcept {
  for (int i = 0; i < scip::kMaxSteps; ++i) {
    const double a = static_cast<double>(i - kFrontStep) * kStepRad;
    std::uint32_t v = kNoObject;
    if (in.count > 0 && in.angle_increment_rad != 0.0) {
      const double k = (a - in.angle_min_rad) / in.angle_increment_rad;
      const long j = std::lround(k);
      if (j >= 0 && j < in.count && std::abs(k - static_cast<double>(j)) <= 0.5 + 1e-9) {
        const float r = in.ranges_m[static_cast<std::size_t>(j)];
        if (std::isnan(r)) v = kError;
        else if (std::isinf(r)) v = r > 0 ? kNoObject : kTooClose;
        else v = static_cast<std::uint32_t>(std::clamp(std::lround(static_cast<double>(r) * 1000.0), 0L, static_cast<long>(kMaxRangeMm)));
        if (v < 20 && !std::isinf(r) && !std::isnan(r)) v = kTooClose;
      }
    }
    out.range_mm[static_cast<std::size_t>(i)] = v;
    out.intensity[static_cast<std::size_t>(i)] = 0;
  }
}

bool CarmenScanProvider::next(scip::FakeScan& out) noexcept {
  if (!reader_) return false;
  try {
    while (reader_->next(*record_)) {
      if (!is_laser(*record_)) continue;
      to_fake_scan(record_->scan, out);
      out.tag = record_->stamp_ns;
      ++served_;
      return true;
    }
  } catch (...) {
  }
  return false;
}

void CarmenScanProvider::sent(std::int64_t tag, std::uint32_t sensor_ms) noexcept {
  if (served_q_ != nullptr) (void)served_q_->try_push(ServedScan{sensor_ms, tag});
}

void ServedScanMatcher::take(ServedScanQueue& q) noexcept {
  ServedScan e;
  while (q.try_pop(e)) {
    if (n_ == kCapacity) {  // none matched for a long time: forget the oldest
      std::copy(ring_.begin() + 1, ring_.end(), ring_.begin());
      --n_;
    }
    ring_[n_++] = e;
  }
}

bool ServedScanMatcher::match(std::uint32_t sensor_ms, StampNs& log_stamp_ns) noexcept {
  for (std::size_t i = 0; i < n_; ++i) {
    if (ring_[i].sensor_ms != sensor_ms) continue;
    log_stamp_ns = ring_[i].log_stamp_ns;
    std::copy(ring_.begin() + static_cast<std::ptrdiff_t>(i) + 1, ring_.begin() + static_cast<std::ptrdiff_t>(n_),
              ring_.begin());
    n_ -= i + 1;
    return true;
  }
  return false;
}

StampNs first_laser_stamp(const std::string& path, const io::LogParams& params) {
  io::CarmenReader reader(path, params);
  auto rec = std::make_unique<io::CarmenRecord>();
  while (reader.next(*rec))
    if (is_laser(*rec)) return rec->stamp_ns;
  throw std::runtime_error(path + ": no laser records (FLASER, RAWLASER, ROBOTLASER1)");
}

}  // namespace agriloc::daemon
