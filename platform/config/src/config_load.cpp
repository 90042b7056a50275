// The loader: reads a YAML file, walks Config::visit() over it and reports
// every problem with FILE:LINE.
#include "agriloc/config/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <system_error>

#include "config_detail.hpp"
#include "config_nav2.hpp"

namespace agriloc::config {

namespace {

using namespace detail;

// ---------------------------------------------------------------------------
// Loader
// ---------------------------------------------------------------------------

int line_of(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

const char* kind_name(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: return "a map";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Null: return "nothing";
    case YAML::NodeType::Scalar: return n.Tag() == "!" ? "a quoted string" : "a scalar";
    default: return "an undefined node";
  }
}

struct Entry {
  std::string key;
  int line{0};  ///< line of the key
  YAML::Node value;
  bool used{false};
};

struct Frame {
  std::string name;  ///< section name ("" for the root)
  bool present{false};
  std::vector<Entry> entries;
  std::vector<std::string> known;  ///< names the visitor asked for
};

bool is_config_key(const std::string& path) {
  static const std::set<std::string> kKeys = [] {
    const auto keys = config_keys();
    return std::set<std::string>(keys.begin(), keys.end());
  }();
  return kKeys.count(path) != 0;
}

class LoadVisitor final : public Checker {
 public:
  /// `nav2`: the translation of a nav2 params file (its lines and names), or nullptr.
  LoadVisitor(const YAML::Node& root, std::string source, const Nav2Translation* nav2 = nullptr)
      : Checker(std::move(source)), nav2_(nav2) {
    if (nav2_ != nullptr) {
      for (const auto& f : nav2_->faults) add(f.line, f.text);
    }
    Frame f;
    f.present = true;
    guard("", [&] { fill(f, root, ""); });
    frames_.push_back(std::move(f));
  }

  // Every callback records its problem and the visit goes on, so one pass
  // reports every problem of the file (and an exception never escapes the
  // ParamSection destructors that call end_section()). finish() throws.
  void begin_section(std::string_view name) override {
    Frame f;
    f.name = std::string(name);
    guard(name, [&] { open_section(f, name); });
    path_.push_back(f.name);
    frames_.push_back(std::move(f));
  }

  void end_section() override {
    check_unknown(frames_.back());
    frames_.pop_back();
    path_.pop_back();
  }

  /// After the visit: unknown top-level sections, then every problem found.
  void finish() {
    check_unknown(frames_.front());
    throw_if_any();
  }

  void real(std::string_view key, double& value, double min, double max, std::string_view help) override {
    guard(key, [&] { do_real(key, value, min, max, help); });
    remember(key, fmt_real(value));
  }
  void integer(std::string_view key, std::int64_t& value, std::int64_t min, std::int64_t max,
               std::string_view help) override {
    guard(key, [&] { do_integer(key, value, min, max, help); });
    remember(key, std::to_string(value));
  }
  void boolean(std::string_view key, bool& value, std::string_view help) override {
    guard(key, [&] { do_boolean(key, value, help); });
    remember(key, value ? "true" : "false");
  }
  void choice_index(std::string_view key, std::size_t& index, std::span<const std::string_view> allowed,
                    std::string_view help) override {
    guard(key, [&] { do_choice(key, index, allowed, help); });
    remember(key, index < allowed.size() ? std::string(allowed[index]) : "?");
  }
  void text(std::string_view key, std::string& value, std::string_view help) override {
    guard(key, [&] { do_text(key, value, help); });
    remember(key, "'" + shown(value) + "'");
  }
  void real_list(std::string_view key, std::span<double> value, double min, double max,
                 std::string_view help) override {
    guard(key, [&] { do_real_list(key, value, min, max, help); });
  }
  void integer_list(std::string_view key, std::span<std::int64_t> value, std::int64_t min, std::int64_t max,
                    std::string_view help) override {
    guard(key, [&] { do_integer_list(key, value, min, max, help); });
  }

 private:
  [[nodiscard]] int line_of_key(const std::string& path) const override {
    const auto it = lines_.find(path);
    return it == lines_.end() ? 0 : it->second;
  }
  [[nodiscard]] std::string shown_key(const std::string& path) const override {
    if (nav2_ == nullptr) return path;
    const auto it = nav2_->names.find(path);
    return it != nav2_->names.end() ? it->second : nav2_->passthrough_prefix + path;
  }
  /// Line of a key whose YAML key node has none (built by the nav2 translation).
  [[nodiscard]] int hinted_line(const std::string& path) const {
    if (nav2_ == nullptr) return 0;
    const auto it = nav2_->lines.find(path);
    return it == nav2_->lines.end() ? 0 : it->second;
  }

  template <typename F>
  void guard(std::string_view key, F&& f) noexcept {
    try {
      f();
    } catch (const Fault& e) {
      failed(key);
      add(e.line, e.text);
    } catch (const YAML::Exception& e) {
      failed(key);
      const int line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
      add(line, location(source_, line) + ": " + e.msg);
    } catch (const std::exception& e) {
      failed(key);
      add(0, source_ + ": " + e.what());
    }
  }

  void open_section(Frame& f, std::string_view name) {
    if (Entry* e = take(name)) {
      if (!e->value.IsNull()) {
        if (!e->value.IsMap()) {
          fail(e->value, e->line, std::string(name), std::string("expected a map of parameters, got ") + kind_name(e->value));
        }
        f.present = true;
        fill(f, e->value, key_path(path_, name));
      }
    }
  }

  void do_real(std::string_view key, double& value, double min, double max, std::string_view help) {
    Entry* e = take(key);
    if (e == nullptr) return;
    value = number(*e, key, min, max, help);
  }

  void do_integer(std::string_view key, std::int64_t& value, std::int64_t min, std::int64_t max,
                  std::string_view help) {
    Entry* e = take(key);
    if (e == nullptr) return;
    value = whole(e->value, e->line, std::string(key), min, max, help);
  }

  void do_boolean(std::string_view key, bool& value, std::string_view /*help*/) {
    Entry* e = take(key);
    if (e == nullptr) return;
    const std::string k(key);
    const YAML::Node& n = e->value;
    if (!n.IsScalar() || n.Tag() == "!") fail(n, e->line, k, std::string("expected true or false, got ") + kind_name(n));
    const std::string& s = n.Scalar();
    if (s == "true" || s == "True" || s == "TRUE") {
      value = true;
    } else if (s == "false" || s == "False" || s == "FALSE") {
      value = false;
    } else {
      fail(n, e->line, k, "expected true or false, got '" + shown(s) + "'");
    }
  }

  void do_choice(std::string_view key, std::size_t& index, std::span<const std::string_view> allowed,
                 std::string_view help) {
    Entry* e = take(key);
    if (e == nullptr) return;
    const std::string k(key);
    if (!e->value.IsScalar()) {
      fail(e->value, e->line, k, "expected one of [" + join(allowed, ", ") + "], got " + kind_name(e->value));
    }
    const std::string problem = check_choice(e->value.Scalar(), allowed);
    if (!problem.empty()) fail(e->value, e->line, k, problem + with_help(help));
    index = static_cast<std::size_t>(std::find(allowed.begin(), allowed.end(), e->value.Scalar()) - allowed.begin());
  }

  void do_text(std::string_view key, std::string& value, std::string_view /*help*/) {
    Entry* e = take(key);
    if (e == nullptr) return;
    if (e->value.IsNull()) {
      value.clear();
      return;
    }
    if (!e->value.IsScalar()) fail(e->value, e->line, std::string(key), std::string("expected a string, got ") + kind_name(e->value));
    value = e->value.Scalar();
  }

  void do_real_list(std::string_view key, std::span<double> value, double min, double max,
                    std::string_view help) {
    Entry* e = take(key);
    if (e == nullptr) return;
    check_list(*e, key, value.size(), "numbers");
    for (std::size_t i = 0; i < value.size(); ++i) {
      Entry item{std::string(key) + "[" + std::to_string(i) + "]", e->line, e->value[i], true};
      value[i] = number(item, item.key, min, max, help);
    }
  }

  void do_integer_list(std::string_view key, std::span<std::int64_t> value, std::int64_t min, std::int64_t max,
                       std::string_view help) {
    Entry* e = take(key);
    if (e == nullptr) return;
    check_list(*e, key, value.size(), "integers");
    for (std::size_t i = 0; i < value.size(); ++i) {
      value[i] = whole(e->value[i], e->line, std::string(key) + "[" + std::to_string(i) + "]", min, max, help);
    }
  }

  /// The entries of a map; a key that is not a plain name or is given twice
  /// is reported and left out.
  void fill(Frame& f, const YAML::Node& map, const std::string& prefix) {
    for (auto it = map.begin(); it != map.end(); ++it) {
      const YAML::Node k = it->first;
      try {
        if (!k.IsScalar()) fail(k, line_of(k), prefix.empty() ? "?" : prefix, "keys must be plain names");
        const std::string name = k.Scalar();
        const int line = line_of(k) > 0 ? line_of(k) : hinted_line(prefix.empty() ? name : prefix + "." + name);
        for (const auto& other : f.entries) {
          if (other.key == name) {
            fail(k, line, prefix.empty() ? name : prefix + "." + name,
                 "duplicate key (first given at line " + std::to_string(other.line) + ")");
          }
        }
        f.entries.push_back({name, line, it->second, false});
      } catch (const Fault& e) {
        add(e.line, e.text);
      }
    }
  }

  Entry* take(std::string_view key) {
    Frame& f = frames_.back();
    f.known.emplace_back(key);
    for (auto& e : f.entries) {
      if (e.key == key) {
        e.used = true;
        lines_[key_path(path_, key)] = e.line;
        return &e;
      }
    }
    return nullptr;
  }

  void check_unknown(const Frame& f) {
    for (const auto& e : f.entries) {
      if (e.used) continue;
      // An internal constant given where it used to be: name its new place.
      if (!path_.empty() && path_.back() != "advanced") {
        const std::string moved = key_path(path_, "advanced." + e.key);
        if (is_config_key(moved)) {
          add(e.line, location(source_, e.line) + ": key '" + shown_key(key_path(path_, shown(e.key))) + "' is now '" +
                          shown_key(moved) +
                          "' (an internal constant: move it there, or leave it out to keep the measured default)");
          continue;
        }
      }
      const std::string suggestion = nearest_name(e.key, f.known);
      const std::string hint = suggestion.empty() ? "" : " (did you mean '" + suggestion + "'?)";
      if (path_.empty()) {
        add(e.line, location(source_, e.line) + ": unknown section '" +
                        (nav2_ != nullptr ? shown_key(shown(e.key)) : shown(e.key)) + "'" + hint);
      } else {
        add(e.line, location(source_, e.line) + ": unknown key '" + shown_key(key_path(path_, shown(e.key))) + "'" + hint);
      }
    }
  }

  void check_list(const Entry& e, std::string_view key, std::size_t n, const char* what) {
    if (!e.value.IsSequence()) {
      fail(e.value, e.line, std::string(key),
           "expected a list of " + std::to_string(n) + " " + what + ", got " + kind_name(e.value));
    }
    if (e.value.size() != n) {
      fail(e.value, e.line, std::string(key),
           "expected a list of " + std::to_string(n) + " " + what + ", got " + std::to_string(e.value.size()) +
               " item" + (e.value.size() == 1 ? "" : "s"));
    }
  }

  double number(const Entry& e, std::string_view key, double min, double max, std::string_view help) {
    const std::string k(key);
    const YAML::Node& n = e.value;
    if (!n.IsScalar() || n.Tag() == "!") fail(n, e.line, k, std::string("expected a number, got ") + kind_name(n));
    const std::string& s = n.Scalar();
    double v = 0.0;
    if (s == ".nan" || s == ".NaN" || s == ".NAN" || s == ".inf" || s == ".Inf" || s == ".INF" || s == "-.inf" ||
        s == "-.Inf" || s == "-.INF" || s == "+.inf") {
      fail(n, e.line, k, "value " + s + " is not a finite number" + with_help(help));
    }
    if (!parse_real(s, v)) fail(n, e.line, k, "expected a number, got '" + shown(s) + "'");
    const std::string problem = check_real(v, shown(s), min, max);
    if (!problem.empty()) fail(n, e.line, k, problem + with_help(help));
    return v;
  }

  std::int64_t whole(const YAML::Node& n, int key_line, const std::string& key, std::int64_t min, std::int64_t max,
                     std::string_view help) {
    if (!n.IsScalar() || n.Tag() == "!") fail(n, key_line, key, std::string("expected an integer, got ") + kind_name(n));
    const std::string& s = n.Scalar();
    std::int64_t v = 0;
    switch (parse_int(s, v)) {
      case IntParse::kOk: break;
      case IntParse::kOverflow:
        fail(n, key_line, key, "value " + shown(s) + " out of range " + range_text(min, max) + with_help(help));
      case IntParse::kNotInt: {
        double d = 0.0;
        fail(n, key_line, key,
             parse_real(s, d) ? "value " + shown(s) + " is not an integer" + with_help(help)
                              : "expected an integer, got '" + shown(s) + "'");
      }
    }
    const std::string problem = check_int(v, min, max);
    if (!problem.empty()) fail(n, key_line, key, problem + with_help(help));
    return v;
  }

  static std::string with_help(std::string_view help) {
    return help.empty() ? std::string{} : " (" + std::string(help) + ")";
  }

  [[noreturn]] void fail(const YAML::Node& n, int fallback_line, const std::string& key, const std::string& what) {
    const int line = (n.IsDefined() && !n.IsNull() && line_of(n) > 0) ? line_of(n) : fallback_line;
    throw Fault{line, location(source_, line) + ": key '" + shown_key(key_path(path_, key)) + "': " + what};
  }

  const Nav2Translation* nav2_{nullptr};
  std::vector<Frame> frames_;
  std::map<std::string, int> lines_;
};

/// yaml-cpp recurses per nesting level; refuse inputs deep enough to threaten
/// the stack before handing them over. Real configurations nest 2 levels.
constexpr std::size_t kMaxConfigBytes = 1u << 20;
constexpr int kMaxNesting = 32;

void check_shape(std::string_view text, const std::string& source) {
  if (text.size() > kMaxConfigBytes) {
    throw ConfigError(source + ": file larger than " + std::to_string(kMaxConfigBytes) + " bytes");
  }
  int depth = 0;
  int line = 1;
  char quote = 0;
  bool comment = false;
  bool line_start = true;
  int dashes = 0;
  int indent = 0;
  for (const char c : text) {
    if (c == '\n') {
      ++line;
      comment = false;
      quote = 0;  // flow scalars spanning lines are rare in configs; stay conservative
      line_start = true;
      dashes = 0;
      indent = 0;
      continue;
    }
    if (comment) continue;
    if (line_start) {
      if (c == ' ') {
        if (++indent > 4 * kMaxNesting) break;
        continue;
      }
      if (c == '-') {
        if (++dashes > kMaxNesting) break;
        continue;
      }
      line_start = false;
    }
    if (quote != 0) {
      if (c == quote) quote = 0;
      continue;
    }
    if (c == '#') {
      comment = true;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxNesting) break;
    } else if (c == ']' || c == '}') {
      depth = std::max(0, depth - 1);
    }
  }
  if (depth > kMaxNesting || dashes > kMaxNesting || indent > 4 * kMaxNesting) {
    throw ConfigError(location(source, line) + ": nesting deeper than " + std::to_string(kMaxNesting) +
                      " levels (not an agriloc configuration)");
  }
}

}  // namespace

Config load_config_text(std::string_view yaml, const std::string& source, std::string_view nav2_node) {
  check_shape(yaml, source);
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml));
  } catch (const YAML::Exception& e) {
    throw ConfigError(location(source, e.mark.line >= 0 ? e.mark.line + 1 : 0) + ": YAML syntax error: " + e.msg);
  }
  if (!root.IsNull() && !root.IsMap()) {
    throw ConfigError(location(source, line_of(root)) +
                      ": the configuration must be a map of sections (laser, amcl, ndt, ...), got " + kind_name(root));
  }
  Config c;
  try {
    if (is_nav2_params(root)) {
      const Nav2Translation tr = translate_nav2(root, source, nav2_node);
      LoadVisitor v(tr.root, source, &tr);
      c.visit(v);
      v.finish();
      c.notes = tr.notes;
      return c;
    }
    LoadVisitor v(root, source);
    c.visit(v);
    v.finish();
  } catch (const YAML::Exception& e) {
    throw ConfigError(location(source, e.mark.line >= 0 ? e.mark.line + 1 : 0) + ": " + e.msg);
  }
  return c;
}

Config load_config(const std::string& path, std::string_view nav2_node) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path + ": cannot open: is a directory");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw ConfigError(path + ": cannot open: " + std::strerror(errno));
  std::string text;
  char chunk[1 << 14];
  for (;;) {
    const std::size_t n = std::fread(chunk, 1, sizeof chunk, f);
    text.append(chunk, n);
    if (n < sizeof chunk || text.size() > kMaxConfigBytes) break;
  }
  const bool bad = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (bad) throw ConfigError(path + ": read error: " + std::strerror(err));
  return load_config_text(text, path, nav2_node);
}

}  // namespace agriloc::config
