#include "agriloc/mapstore/tiled_field.hpp"

#include <algorithm>
#include <cmath>

#include "agriloc/io/io_error.hpp"

namespace agriloc::mapstore {
namespace {
constexpr double kNdtCapM = 2.55;  // ndt::NdtMap::kDistanceCapM (outside the map)
}  // namespace
TiledLikelihoodField::TiledLikelihoodField(const TileStore& store, const amcl::LikelihoodFieldParams& params)
    : store_(&store) {
  const Header& h = store.header();
  // The key -> value tables of the dense field depend only on the parameters
  // and the resolution: take them from a one-cell field so they are identical.
  OccupancyGrid one(1, 1, h.resolution_m, Pose2{});
  const amcl::LikelihoodField dense(one, params);
  const auto keys = dense.distance_of_key().size();  // saturated key of the dense field = keys - 1
  if (!dense.exact_keys() || keys > static_cast<std::size_t>(h.saturated_key) + 1) {
    throw io::IoError(store.file().path() + ": compiled distance cap " + std::to_string(h.distance_cap_m) +
                      " m is below laser_likelihood_max_dist " + std::to_string(params.max_dist_m) +
                      " m; recompile with 'agriloc map compile --distance-cap'");
  }
  const std::size_t n = static_cast<std::size_t>(h.saturated_key) + 1;
  ll_of_key_.resize(n);
  distance_of_key_.resize(n);
  ndt_cm_of_key_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t dk = std::min(k, keys - 1);
    ll_of_key_[k] = dense.log_likelihood_of_key()[dk];
    distance_of_key_[k] = dense.distance_of_key()[dk];
    const double cm = std::sqrt(static_cast<double>(k)) * h.resolution_m * 100.0;
    ndt_cm_of_key_[k] = k + 1 == n ? std::uint8_t{255} : static_cast<std::uint8_t>(std::min(255.0, std::round(cm)));
  }
}

double TiledLikelihoodField::ndt_distance_m(Point2 p) const noexcept {
  int col = 0;
  int row = 0;
  store_->world_to_cell(p, col, row);
  if (static_cast<unsigned>(col) >= static_cast<unsigned>(store_->width()) ||
      static_cast<unsigned>(row) >= static_cast<unsigned>(store_->height())) {
    return kNdtCapM;
  }
  return 0.01 * static_cast<double>(ndt_cm_of_key_[store_->key(col, row)]);
}

}  // namespace agriloc::mapstore
