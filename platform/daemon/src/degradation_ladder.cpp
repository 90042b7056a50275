#include "degradation_ladder.hpp"

#include <algorithm>

namespace agriloc::daemon {

bool DegradationLadder::on_scan(const ScanCost& cost, double budget_ns, double period_ns, bool adapt) noexcept {
  double& ewma = cost.filter_updated ? update_ewma_ns_ : predict_ewma_ns_;
  ewma = ewma == 0.0 ? cost.compute_ns : 0.9 * ewma + 0.1 * cost.compute_ns;
  if (cost.filter_updated)
    update_busy_ewma_ns_ = update_busy_ewma_ns_ == 0.0 ? cost.busy_ns : 0.9 * update_busy_ewma_ns_ + 0.1 * cost.busy_ns;
  if (!adapt) return false;
  if (hold_ > 0) --hold_;
  const double load = std::max(std::max(predict_ewma_ns_, update_ewma_ns_) / budget_ns,
                               std::max(predict_ewma_ns_, update_busy_ewma_ns_) / period_ns);
  const bool up = load > kUpFraction && level_ < kMaxLevel;
  const bool down = level_ > 0 && load * 2.0 < kDownFraction;
  if (hold_ != 0 || !(up || down)) return false;
  level_ += up ? 1 : -1;
  ++(up ? up_ : down_);
  hold_ = kHoldScans;
  predict_ewma_ns_ = 0.0;
  update_ewma_ns_ = 0.0;
  update_busy_ewma_ns_ = 0.0;
  max_level_ = std::max(max_level_, level_);
  return true;
}

}  // namespace agriloc::daemon
