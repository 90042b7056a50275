#pragma once
// Parameter description protocol.
//
// Every component keeps its parameters in a plain struct with defaults and
// units in the field names, plus a `visit(ParamVisitor&)` member that names
// each field once, with its allowed range and a one-line help text:
//
//   struct FooParams {
//     double max_range_m{30.0};
//     void visit(ParamVisitor& v) {
//       v.real("max_range_m", max_range_m, 0.1, 100.0, "maximum usable range [m]");
//     }
//   };
//
// The configuration loader (platform/config) implements ParamVisitor to read
// YAML, validate ranges and reject unknown keys; other visitors print the
// defaults or dump the effective configuration. Keys are relative to the
// component's section; sections nest with begin_section/end_section.
// Nothing here allocates or does I/O.

#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>

namespace agriloc {

class ParamVisitor {
 public:
  virtual ~ParamVisitor() = default;

  virtual void begin_section(std::string_view name) = 0;
  virtual void end_section() = 0;

  /// A real number in [min, max]; NaN and infinities are always rejected.
  virtual void real(std::string_view key, double& value, double min, double max,
                    std::string_view help) = 0;
  /// An integer in [min, max].
  virtual void integer(std::string_view key, std::int64_t& value, std::int64_t min,
                       std::int64_t max, std::string_view help) = 0;
  virtual void boolean(std::string_view key, bool& value, std::string_view help) = 0;
  /// A string that must be one of `allowed`.
  virtual void choice(std::string_view key, std::string& value,
                      std::initializer_list<std::string_view> allowed, std::string_view help) = 0;
  /// Free text (a path, a host name, a frame id). May be empty.
  virtual void text(std::string_view key, std::string& value, std::string_view help) = 0;
  /// A fixed-length list of reals, each in [min, max] (e.g. a pose [x, y, yaw]).
  virtual void real_list(std::string_view key, std::span<double> value, double min, double max,
                         std::string_view help) = 0;
  /// A fixed-length list of integers, each in [min, max].
  virtual void integer_list(std::string_view key, std::span<std::int64_t> value,
                            std::int64_t min, std::int64_t max, std::string_view help) = 0;
};

/// RAII helper: `ParamSection s(v, "amcl");` ... end of scope closes it.
class ParamSection {
 public:
  ParamSection(ParamVisitor& v, std::string_view name) : v_(v) { v_.begin_section(name); }
  ~ParamSection() { v_.end_section(); }
  ParamSection(const ParamSection&) = delete;
  ParamSection& operator=(const ParamSection&) = delete;

 private:
  ParamVisitor& v_;
};

}  // namespace agriloc
