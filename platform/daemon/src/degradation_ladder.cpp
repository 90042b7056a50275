#include "degradation_ladder.hpp"

#include <algorithm>

namespace agriloc::daemon {
namespace {
constexpr double kEwmaWeight = 0.1;
void ewma(double& avg, double x) noexcept { avg = avg == 0.0 ? x : (1.0 - kEwmaWeight) * avg + kEwmaWeight * x; }
}  // namespace

bool DegradationLadder::on_scan(const ScanCost& cost, double budget_ns, double period_ns, bool adapt) noexcept {
  ewma(cost.filter_updated ? update_ewma_ns_ : predict_ewma_ns_, cost.compute_ns);
  if (cost.filter_updated) ewma(update_busy_ewma_ns_, cost.busy_ns);
  if (!adapt) return false;
  if (hold_ > 0) --hold_;
  load_ = std::max(std::max(predict_ewma_ns_, update_ewma_ns_) / budget_ns,
                   std::max(predict_ewma_ns_, update_busy_ewma_ns_) / period_ns);
  const bool up = load_ > kUpFraction && level_ < kMaxLevel;
  const bool down = level_ > 0 && load_ * 2.0 < kDownFraction;
  if (hold_ != 0 || !(up || down)) return false;
  level_ += up ? 1 : -1;
  ++(up ? up_ : down_);
  max_level_ = std::max(max_level_, level_);
  hold_ = kHoldScans;
  predict_ewma_ns_ = 0.0;
  update_ewma_ns_ = 0.0;
  update_busy_ewma_ns_ = 0.0;
  return true;
}

}  // namespace agriloc::daemon
