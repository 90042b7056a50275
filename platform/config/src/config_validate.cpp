// validate(): the range, choice and rule checks over a Config already in memory.
#include "agriloc/config/config.hpp"

#include "config_detail.hpp"

namespace agriloc::config {

namespace {

using namespace detail;

// GCC 12 reports a false -Wrestrict inside std::operator+(const char*, std::string&&)
// in text() when shown() is not inlined into it.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
/// Visitor that checks values already in a Config (validate()).
class CheckVisitor final : public Checker {
 public:
  CheckVisitor() : Checker("config") {}
  void begin_section(std::string_view name) override { path_.emplace_back(name); }
  void end_section() override { path_.pop_back(); }
  void real(std::string_view key, double& value, double min, double max, std::string_view help) override {
    report(key, check_real(value, fmt_real(value), min, max), help);
    remember(key, fmt_real(value));
  }
  void integer(std::string_view key, std::int64_t& value, std::int64_t min, std::int64_t max,
               std::string_view help) override {
    report(key, check_int(value, min, max), help);
    remember(key, std::to_string(value));
  }
  void boolean(std::string_view key, bool& value, std::string_view) override {
    remember(key, value ? "true" : "false");
  }
  void choice_index(std::string_view key, std::size_t& index, std::span<const std::string_view> allowed,
                    std::string_view help) override {
    if (index >= allowed.size()) {
      report(key, "value #" + std::to_string(index) + " is not one of [" + join(allowed, ", ") + "]", help);
    } else {
      remember(key, std::string(allowed[index]));
    }
  }
  void text(std::string_view key, std::string& value, std::string_view) override {
    remember(key, "'" + shown(value) + "'");
  }
  void real_list(std::string_view key, std::span<double> value, double min, double max,
                 std::string_view help) override {
    for (std::size_t i = 0; i < value.size(); ++i) {
      report(std::string(key) + "[" + std::to_string(i) + "]", check_real(value[i], fmt_real(value[i]), min, max), help);
    }
  }
  void integer_list(std::string_view key, std::span<std::int64_t> value, std::int64_t min, std::int64_t max,
                    std::string_view help) override {
    for (std::size_t i = 0; i < value.size(); ++i) {
      report(std::string(key) + "[" + std::to_string(i) + "]", check_int(value[i], min, max), help);
    }
  }

 private:
  [[nodiscard]] int line_of_key(const std::string&) const override { return 0; }
  void report(std::string_view key, const std::string& problem, std::string_view help) {
    if (problem.empty()) return;
    failed(key);
    add(0, "config: key '" + key_path(path_, key) + "': " + problem + (help.empty() ? "" : " (" + std::string(help) + ")"));
  }
};
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace

void validate(Config& config) {
  CheckVisitor v;
  config.visit(v);
  v.throw_if_any();
}

}  // namespace agriloc::config
