// The "did you mean" suggestions for unknown keys, sections and choices.
#include "agriloc/config/config.hpp"

#include <algorithm>

namespace agriloc::config {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1);
  std::vector<std::size_t> cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0u : 1u);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string nearest_name(std::string_view name, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = static_cast<std::size_t>(-1);
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(name.substr(0, 256), c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best_d <= max_suggestion_distance(name) ? best : std::string{};
}

std::size_t max_suggestion_distance(std::string_view name) { return std::max<std::size_t>(2, name.size() / 3); }

}  // namespace agriloc::config
