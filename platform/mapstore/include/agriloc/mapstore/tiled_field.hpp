#pragma once
// The estimator's distance-based map queries served from a TileStore:
//   * TiledLikelihoodField: amcl::FieldView with exactly the values of
//     amcl::LikelihoodField over the same map and parameters (the same
//     key -> distance / log p tables, built by LikelihoodField itself);
//   * ndt_distance_m(): the NDT fitness distance field (centimetres,
//     saturated at 2.55 m), the values of ndt::NdtMap::distance_m().
// Requires the compiled distance cap to cover laser_likelihood_max_dist (the
// constructor throws io::IoError naming the file otherwise); the NDT field is
// exact when the cap is >= 2.55 m (the default), else it saturates at the cap.
//
// Thread rules: as the TileStore (lookups are const reads).

#include <array>
#include <cstdint>
#include <vector>

#include "agriloc/amcl/field_view.hpp"
#include "agriloc/mapstore/tile_store.hpp"

namespace agriloc::mapstore {

class TiledLikelihoodField final : public amcl::FieldView {
 public:
  TiledLikelihoodField(const TileStore& store, const amcl::LikelihoodFieldParams& params);

  [[nodiscard]] float log_likelihood(int col, int row) const noexcept override {
    return ll_of_key_[store_->key(col, row)];
  }
  [[nodiscard]] float distance_m(int col, int row) const noexcept override {
    return distance_of_key_[store_->key(col, row)];
  }
  [[nodiscard]] int width() const noexcept override { return store_->width(); }
  [[nodiscard]] int height() const noexcept override { return store_->height(); }

  /// NdtMap::distance_m() of world point p (2.55 m outside the map).
  [[nodiscard]] double ndt_distance_m(Point2 p) const noexcept;

 private:
  const TileStore* store_;
  /// Indexed by the stored key (0 .. saturated_key).
  std::vector<float> ll_of_key_;
  std::vector<float> distance_of_key_;
  std::vector<std::uint8_t> ndt_cm_of_key_;
};

}  // namespace agriloc::mapstore
