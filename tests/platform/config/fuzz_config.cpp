// Fuzz target: arbitrary bytes as a configuration file must give a Config or a
// ConfigError, never a crash or another exception type.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "agriloc/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  try {
    agriloc::config::Config c = agriloc::config::load_config_text(in, "fuzz.yaml");
    agriloc::config::validate(c);  // a loaded config is always valid
    // ... and passes every constructor's assertion (they abort otherwise).
    agriloc::assert_params(c.laser, "laser");
    agriloc::assert_params(c.amcl, "amcl");
    agriloc::assert_params(c.ndt, "ndt");
    agriloc::assert_params(c.localizer, "localizer");
    agriloc::assert_params(c.scip, "scip");
  } catch (const agriloc::config::ConfigError&) {
  }
  return 0;
}
