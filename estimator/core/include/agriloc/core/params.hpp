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
// Modes are enums, not strings: each enum `E` declares its YAML names with
// an ADL-found `enum_names(E)` returning one name per enumerator in order
// (enumerators 0..N-1), e.g.
//
//   enum class Fusion : std::uint8_t { kPaper, kInject };
//   constexpr std::array<std::string_view, 2> enum_names(Fusion) { return {"paper", "inject"}; }
//   ...
//   v.choice("fusion", fusion, "feedback of NDT into the filter");
//
// The loader parses the name once at start-up; the code compares enums.
// Nothing here allocates or does I/O.

#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>

namespace agriloc {

/// An enum with YAML names: `enum_names(E{})` lists one name per enumerator.
template <typename E>
concept NamedEnum = std::is_enum_v<E> && requires(E e) {
  { enum_names(e) } -> std::convertible_to<std::span<const std::string_view>>;
};

/// The YAML name of an enumerator ("" for a value outside the list).
template <NamedEnum E>
[[nodiscard]] constexpr std::string_view name_of(E value) noexcept {
  constexpr auto names = enum_names(E{});
  const auto i = static_cast<std::size_t>(value);
  return i < names.size() ? names[i] : std::string_view{};
}

/// The enumerator named `name`, if any (exact match).
template <NamedEnum E>
[[nodiscard]] constexpr std::optional<E> parse_name(std::string_view name) noexcept {
  constexpr auto names = enum_names(E{});
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<E>(i);
  }
  return std::nullopt;
}

/// "a, b, c": the names of an enum for messages and help.
template <NamedEnum E>
[[nodiscard]] std::string names_text() {
  std::string out;
  for (const std::string_view n : enum_names(E{})) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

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
  /// One of `names`, held as its index (see choice() below for enums).
  virtual void choice_index(std::string_view key, std::size_t& index,
                            std::span<const std::string_view> names, std::string_view help) = 0;
  /// Free text (a path, a host name, a frame id). May be empty.
  virtual void text(std::string_view key, std::string& value, std::string_view help) = 0;
  /// A fixed-length list of reals, each in [min, max] (e.g. a pose [x, y, yaw]).
  virtual void real_list(std::string_view key, std::span<double> value, double min, double max,
                         std::string_view help) = 0;
  /// A fixed-length list of integers, each in [min, max].
  virtual void integer_list(std::string_view key, std::span<std::int64_t> value,
                            std::int64_t min, std::int64_t max, std::string_view help) = 0;

  /// A rule over fields of this section visited before it (a cross-field
  /// rule or an allowed set a range cannot state): `ok` false is an error of
  /// the first of `keys` present in the file. Visitors that check report it
  /// with the current values of `keys`; the others ignore it or print `what`.
  virtual void rule(bool ok, std::initializer_list<std::string_view> keys, std::string_view what) = 0;

  /// A mode: an enum whose YAML names come from enum_names(E).
  template <NamedEnum E>
  void choice(std::string_view key, E& value, std::string_view help) {
    static constexpr auto kNames = enum_names(E{});
    auto index = static_cast<std::size_t>(value);
    choice_index(key, index, kNames, help);
    value = static_cast<E>(index);
  }
};

/// The constructors' check of their parameter struct: every range, choice and
/// rule of its visit(). The configuration loader has already rejected a file
/// that breaks one (with file, line and key), so a failure here is a broken
/// invariant (a Config built in code and not passed through config::validate):
/// it prints the first problem to stderr and aborts. Start-up only.
class ParamAssert final : public ParamVisitor {
 public:
  explicit ParamAssert(std::string_view section) : section_(section) {}
  void begin_section(std::string_view) override {}
  void end_section() override {}
  void real(std::string_view key, double& value, double min, double max, std::string_view) override {
    if (!(value >= min && value <= max)) fail(key, "value out of range");
  }
  void integer(std::string_view key, std::int64_t& value, std::int64_t min, std::int64_t max,
               std::string_view) override {
    if (value < min || value > max) fail(key, "value out of range");
  }
  void boolean(std::string_view, bool&, std::string_view) override {}
  void choice_index(std::string_view key, std::size_t& index, std::span<const std::string_view> names,
                    std::string_view) override {
    if (index >= names.size()) fail(key, "not one of the named modes");
  }
  void text(std::string_view, std::string&, std::string_view) override {}
  void real_list(std::string_view key, std::span<double> value, double min, double max,
                 std::string_view) override {
    for (const double x : value) {
      if (!(x >= min && x <= max)) fail(key, "list item out of range");
    }
  }
  void integer_list(std::string_view key, std::span<std::int64_t> value, std::int64_t min, std::int64_t max,
                    std::string_view) override {
    for (const std::int64_t x : value) {
      if (x < min || x > max) fail(key, "list item out of range");
    }
  }
  void rule(bool ok, std::initializer_list<std::string_view> keys, std::string_view what) override {
    if (!ok) fail(keys.size() > 0 ? *keys.begin() : std::string_view{}, what);
  }

 private:
  [[noreturn]] void fail(std::string_view key, std::string_view what) const {
    std::fprintf(stderr, "agriloc: broken invariant: %.*s.%.*s: %.*s (parameters not validated by the loader)\n",
                 static_cast<int>(section_.size()), section_.data(), static_cast<int>(key.size()), key.data(),
                 static_cast<int>(what.size()), what.data());
    std::abort();
  }
  std::string_view section_;
};

/// Aborts unless `params` (a struct with visit()) passes its own ranges and rules.
template <typename P>
void assert_params(const P& params, std::string_view section) {
  P copy = params;  // visit() takes mutable references; nothing is changed
  ParamAssert a(section);
  copy.visit(a);
}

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
