#pragma once
// A read-only view of a likelihood field by cell, so the sensor model's map
// queries can be served by the dense LikelihoodField (the whole map in
// memory) or by a tiled working set of a compiled map (platform/mapstore's
// TiledLikelihoodField), with the same values.
//
// Cells are indexed (col, row) as OccupancyGrid; any (col, row), inside the
// map or not, is a valid query (outside: the saturated values).
// Thread rules: as the implementation (the dense field is immutable).

#include "agriloc/amcl/likelihood_field.hpp"

namespace agriloc::amcl {

class FieldView {
 public:
  virtual ~FieldView() = default;
  /// log p(endpoint in cell (col, row)), see likelihood_field.hpp.
  [[nodiscard]] virtual float log_likelihood(int col, int row) const noexcept = 0;
  /// Distance [m] to the nearest obstacle centre, saturated at max_dist_m.
  [[nodiscard]] virtual float distance_m(int col, int row) const noexcept = 0;
  [[nodiscard]] virtual int width() const noexcept = 0;
  [[nodiscard]] virtual int height() const noexcept = 0;

 protected:
  FieldView() = default;
  FieldView(const FieldView&) = default;
  FieldView& operator=(const FieldView&) = default;
};

/// The dense field behind the view (it must outlive the view).
class DenseFieldView final : public FieldView {
 public:
  explicit DenseFieldView(const LikelihoodField& field) noexcept : field_(&field) {}
  [[nodiscard]] float log_likelihood(int col, int row) const noexcept override {
    return field_->log_likelihood(col, row);
  }
  [[nodiscard]] float distance_m(int col, int row) const noexcept override { return field_->distance_m(col, row); }
  [[nodiscard]] int width() const noexcept override { return field_->width(); }
  [[nodiscard]] int height() const noexcept override { return field_->height(); }

 private:
  const LikelihoodField* field_;
};

}  // namespace agriloc::amcl
