#include "agriloc/config/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <system_error>

namespace agriloc::config {

void Config::visit(ParamVisitor& v) {
  const auto section = [&v](std::string_view name, auto& params) {
    ParamSection s(v, name);
    params.visit(v);
  };
  section("laser", laser);
  section("amcl", amcl);
  section("ndt", ndt);
  section("localizer", localizer);
  section("scip", scip);
  section("can", can);
  section("daemon", daemon);
  section("dds", dds);
  section("map", map);
  section("log", log);
  // Rules across sections (keys are full paths here).
  using runtime::OdomSource;
  using runtime::ScanSource;
  const bool scan_from_log = daemon.scan_source == ScanSource::kLog;
  v.rule(!scan_from_log || !daemon.replay_log.empty(), {"daemon.scan_source", "daemon.replay_log"},
         "daemon.scan_source 'log' needs daemon.replay_log (a CARMEN log)");
  v.rule(!scan_from_log || daemon.odom_source == OdomSource::kCandump || can.source == can::SourceKind::kReplay,
         {"daemon.scan_source", "daemon.odom_source", "can.source"},
         "daemon.scan_source 'log' needs odometry from a log too (daemon.odom_source 'candump' or can.source "
         "'replay'): logged scans and live wheels share no clock");
  v.rule(!scan_from_log || daemon.replay_realtime == can.replay_realtime,
         {"daemon.replay_realtime", "can.replay_realtime"},
         "daemon.replay_realtime must equal can.replay_realtime with daemon.scan_source 'log': both logs paced "
         "by their stamps, or both as fast as processed");
}

namespace {

// ---------------------------------------------------------------------------
// Formatting helpers
// ---------------------------------------------------------------------------

std::string fmt_real(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

/// A real as YAML that reads back exactly and reads as a real ("2.0", not "2").
std::string yaml_real(double v) {
  std::string s = fmt_real(v);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

std::string yaml_string(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  out += '"';
  return out;
}

std::string join(std::span<const std::string_view> items, std::string_view sep) {
  std::string out;
  for (const auto& i : items) {
    if (!out.empty()) out += sep;
    out += i;
  }
  return out;
}

/// Printable, bounded copy of user text for messages.
std::string shown(std::string_view s) {
  constexpr std::size_t kMax = 60;
  std::string out(s.substr(0, kMax));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) == 0x7f) c = '?';
  }
  if (s.size() > kMax) out += "...";
  return out;
}

bool parse_real(std::string_view s, double& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, v, std::chars_format::general);
  return r.ec == std::errc{} && r.ptr == e;
}

enum class IntParse { kOk, kNotInt, kOverflow };

IntParse parse_int(std::string_view s, std::int64_t& v) {
  if (s.empty()) return IntParse::kNotInt;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  if (b == e) return IntParse::kNotInt;
  const auto r = std::from_chars(b, e, v, 10);
  if (r.ec == std::errc::result_out_of_range) return IntParse::kOverflow;
  return r.ec == std::errc{} && r.ptr == e ? IntParse::kOk : IntParse::kNotInt;
}

/// Key path "amcl.alpha1" from the section stack and a key.
std::string key_path(const std::vector<std::string>& sections, std::string_view key) {
  std::string out;
  for (const auto& s : sections) {
    out += s;
    out += '.';
  }
  out += key;
  return out;
}

std::string location(const std::string& source, int line) {
  return line > 0 ? source + ":" + std::to_string(line) : source;
}

// ---------------------------------------------------------------------------
// Range checks shared by the loader and validate()
// ---------------------------------------------------------------------------

std::string range_text(double lo, double hi) { return "[" + fmt_real(lo) + ", " + fmt_real(hi) + "]"; }
std::string range_text(std::int64_t lo, std::int64_t hi) {
  return "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

/// "" if fine, else the problem ("value 12 out of range [0, 10]").
std::string check_real(double v, const std::string& text, double lo, double hi) {
  if (!std::isfinite(v)) return "value " + text + " is not a finite number";
  if (v < lo || v > hi) return "value " + text + " out of range " + range_text(lo, hi);
  return "";
}

std::string check_int(std::int64_t v, std::int64_t lo, std::int64_t hi) {
  if (v < lo || v > hi) return "value " + std::to_string(v) + " out of range " + range_text(lo, hi);
  return "";
}

std::string check_choice(const std::string& v, std::span<const std::string_view> allowed) {
  if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return "";
  std::vector<std::string> cands(allowed.begin(), allowed.end());
  const std::string near = nearest_name(v, cands);
  return "value '" + shown(v) + "' is not one of [" + join(allowed, ", ") + "]" +
         (near.empty() ? "" : " (did you mean '" + near + "'?)");
}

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

/// A problem found while loading: its line (0 = none) and the message.
struct Fault {
  int line{0};
  std::string text;
};

/// What the checking visitors share: the section path, every problem found
/// (all of them, in one pass), the value of each key visited so far (for
/// rule messages) and the keys that already failed (a rule over a key that
/// failed is not evaluated: it would only repeat the problem).
class Checker : public ParamVisitor {
 public:
  explicit Checker(std::string source) : source_(std::move(source)) {}

  void rule(bool ok, std::initializer_list<std::string_view> keys, std::string_view what) override {
    if (ok || keys.size() == 0) return;
    std::vector<std::string> paths;
    for (const std::string_view k : keys) {
      paths.push_back(path_.empty() ? std::string(k) : key_path(path_, k));
      if (failed_.count(paths.back()) != 0) return;
    }
    // Report at the first key given in the file (the first key if none is).
    std::size_t at = 0;
    for (std::size_t i = 0; i < paths.size(); ++i) {
      if (line_of_key(paths[i]) > 0) {
        at = i;
        break;
      }
    }
    std::string values;  // short names within a section, full paths across sections
    for (const auto& p : paths) {
      const auto it = values_.find(p);
      if (it == values_.end()) continue;
      values += (values.empty() ? " (" : ", ") + (path_.empty() ? p : p.substr(p.rfind('.') + 1)) + " " + it->second;
    }
    if (!values.empty()) values += ")";
    const int line = line_of_key(paths[at]);
    add(line, location(source_, line) + ": key '" + paths[at] + "': " + std::string(what) + values);
  }

  /// Throws ConfigError with every problem, ordered by line (stable).
  void throw_if_any() {
    if (problems_.empty()) return;
    std::stable_sort(problems_.begin(), problems_.end(),
                     [](const Fault& a, const Fault& b) { return a.line < b.line; });
    std::vector<std::string> texts;
    texts.reserve(problems_.size());
    for (auto& p : problems_) texts.push_back(std::move(p.text));
    throw ConfigError(std::move(texts));
  }

 protected:
  /// Line of "section.key" in the file (0 if not given or not from a file).
  [[nodiscard]] virtual int line_of_key(const std::string& path) const = 0;

  void add(int line, std::string text) { problems_.push_back({line, std::move(text)}); }
  void failed(std::string_view key) { failed_.insert(key_path(path_, key)); }
  void remember(std::string_view key, std::string value) { values_[key_path(path_, key)] = std::move(value); }

  std::string source_;
  std::vector<std::string> path_;

 private:
  std::vector<Fault> problems_;
  std::map<std::string, std::string> values_;
  std::set<std::string> failed_;
};

class LoadVisitor final : public Checker {
 public:
  LoadVisitor(const YAML::Node& root, std::string source) : Checker(std::move(source)) {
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
        fill(f, e->value, std::string(name));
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
        for (const auto& other : f.entries) {
          if (other.key == name) {
            fail(k, line_of(k), prefix.empty() ? name : prefix + "." + name,
                 "duplicate key (first given at line " + std::to_string(other.line) + ")");
          }
        }
        f.entries.push_back({name, line_of(k), it->second, false});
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
          add(e.line, location(source_, e.line) + ": key '" + key_path(path_, shown(e.key)) + "' is now '" + moved +
                          "' (an internal constant: move it there, or leave it out to keep the measured default)");
          continue;
        }
      }
      const std::string suggestion = nearest_name(e.key, f.known);
      const std::string hint = suggestion.empty() ? "" : " (did you mean '" + suggestion + "'?)";
      if (path_.empty()) {
        add(e.line, location(source_, e.line) + ": unknown section '" + shown(e.key) + "'" + hint);
      } else {
        add(e.line, location(source_, e.line) + ": unknown key '" + key_path(path_, shown(e.key)) + "'" + hint);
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
    throw Fault{line, location(source_, line) + ": key '" + key_path(path_, key) + "': " + what};
  }

  std::vector<Frame> frames_;
  std::map<std::string, int> lines_;
};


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

// ---------------------------------------------------------------------------
// Dumper and key lister
// ---------------------------------------------------------------------------

std::string section_comment(std::string_view name) {
  if (name == "advanced") {
    return "Internal constants: defaults measured on the simulated plantation and MIT CSAIL; a site\n"
           "# should not need to change them.";
  }
  static const std::map<std::string_view, std::string_view> kNotes = {
      {"laser", "Laser scanner geometry. Defaults: Hokuyo UTM-30LX (1081 steps over 270 deg, 0.1..30 m, 40 Hz),\n"
                "# mounted at the base origin facing forward."},
      {"amcl", "AMCL particle filter. Names follow nav2_amcl, so Nav2 settings port directly. Defaults: the\n"
               "# paper's (section III.E: alpha1..alpha4 = 0.2, update_min_d = 0.2 m, update_min_a = 0.5 rad),\n"
               "# nav2_amcl's otherwise."},
      {"ndt", "2D NDT scan-to-map registration. Defaults: the paper's (section III.E: resolution 2.0 m,\n"
              "# step size 0.1, transformation epsilon 0.01, fitness-score threshold 2.0)."},
      {"localizer", "The AMCL+NDT loop."},
      {"scip", "Hokuyo driver (SCIP 2.0 over tty, TCP or USB)."},
      {"can", "Husky A300 wheel odometry over SocketCAN (Lynx motor drivers)."},
      {"daemon", "agrilocd runtime: input sources, deadlines, pose persistence, initial pose, threads."},
      {"dds", "ROS 2 publishing over Cyclone DDS. Cyclone itself is configured through CYCLONEDDS_URI:\n"
              "# config/cyclonedds-lo.xml (loopback only; development and tests) or\n"
              "# config/cyclonedds-robot.xml (the robot's network; installed with the package)."},
      {"map", "The map_server map (YAML + PGM, ROS conventions). On a robot the map lives at\n"
              "# /etc/agriloc/map.yaml with its image next to it."},
      {"log", "Replay of CARMEN logs (.clf)."},
  };
  const auto it = kNotes.find(name);
  return it == kNotes.end() ? std::string{} : std::string(it->second);
}

class DumpVisitor final : public ParamVisitor {
 public:
  std::string out;

  void begin_section(std::string_view name) override {
    const std::string note = section_comment(name);
    out += "\n";
    if (!note.empty()) out += indent() + "# " + note + "\n";
    out += indent() + std::string(name) + ":\n";
    ++depth_;
  }
  void end_section() override { --depth_; }
  void real(std::string_view key, double& v, double min, double max, std::string_view help) override {
    line(key, yaml_real(v), std::string(help) + "; range " + range_text(min, max));
  }
  void integer(std::string_view key, std::int64_t& v, std::int64_t min, std::int64_t max,
               std::string_view help) override {
    line(key, std::to_string(v), std::string(help) + "; range " + range_text(min, max));
  }
  void boolean(std::string_view key, bool& v, std::string_view help) override {
    line(key, v ? "true" : "false", std::string(help) + "; true or false");
  }
  void choice_index(std::string_view key, std::size_t& index, std::span<const std::string_view> allowed,
                    std::string_view help) override {
    line(key, yaml_string(allowed[index]), std::string(help) + "; one of " + join(allowed, ", "));
  }
  void text(std::string_view key, std::string& v, std::string_view help) override {
    line(key, yaml_string(v), std::string(help));
  }
  void real_list(std::string_view key, std::span<double> v, double min, double max, std::string_view help) override {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + yaml_real(v[i]);
    line(key, s + "]", std::string(help) + "; each in " + range_text(min, max));
  }
  void integer_list(std::string_view key, std::span<std::int64_t> v, std::int64_t min, std::int64_t max,
                    std::string_view help) override {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
    line(key, s + "]", std::string(help) + "; each in " + range_text(min, max));
  }
  void rule(bool, std::initializer_list<std::string_view>, std::string_view what) override {
    out += indent() + "# rule: " + std::string(what) + "\n";
  }

 private:
  [[nodiscard]] std::string indent() const { return std::string(static_cast<std::size_t>(2 * depth_), ' '); }
  void line(std::string_view key, const std::string& value, const std::string& help) {
    out += indent() + "# " + help + "\n";
    out += indent() + std::string(key) + ": " + value + "\n";
  }
  int depth_{0};
};

class KeyVisitor final : public ParamVisitor {
 public:
  std::vector<std::string> keys;
  void begin_section(std::string_view name) override { path_.emplace_back(name); }
  void end_section() override { path_.pop_back(); }
  void real(std::string_view k, double&, double, double, std::string_view) override { add(k); }
  void integer(std::string_view k, std::int64_t&, std::int64_t, std::int64_t, std::string_view) override { add(k); }
  void boolean(std::string_view k, bool&, std::string_view) override { add(k); }
  void choice_index(std::string_view k, std::size_t&, std::span<const std::string_view>, std::string_view) override {
    add(k);
  }
  void text(std::string_view k, std::string&, std::string_view) override { add(k); }
  void real_list(std::string_view k, std::span<double>, double, double, std::string_view) override { add(k); }
  void integer_list(std::string_view k, std::span<std::int64_t>, std::int64_t, std::int64_t,
                    std::string_view) override {
    add(k);
  }
  void rule(bool, std::initializer_list<std::string_view>, std::string_view) override {}

 private:
  void add(std::string_view k) { keys.push_back(key_path(path_, k)); }
  std::vector<std::string> path_;
};

}  // namespace

// ---------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------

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

Config load_config_text(std::string_view yaml, const std::string& source) {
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
    LoadVisitor v(root, source);
    c.visit(v);
    v.finish();
  } catch (const YAML::Exception& e) {
    throw ConfigError(location(source, e.mark.line >= 0 ? e.mark.line + 1 : 0) + ": " + e.msg);
  }
  return c;
}

Config load_config(const std::string& path) {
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
  return load_config_text(text, path);
}

void validate(Config& config) {
  CheckVisitor v;
  config.visit(v);
  v.throw_if_any();
}

std::string dump_config(const Config& config) {
  Config copy = config;  // visit() takes mutable references; the dump only reads
  DumpVisitor v;
  v.out =
      "# agriloc configuration: every parameter, grouped by component, with its default.\n"
      "# Installed as /etc/agriloc/agriloc.yaml. Keys left out keep these defaults; unknown keys,\n"
      "# wrong types and out-of-range values are rejected with FILE:LINE and the allowed range.\n"
      "# Check a file:        agriloc config --check FILE\n"
      "# Regenerate this one: agriloc config --print-defaults > config/agriloc.yaml\n"
      "# Units are in the key names (_m, _s, _hz, _rad) or in the comment.\n";
  copy.visit(v);
  return v.out;
}

std::vector<std::string> config_keys() {
  Config c;
  KeyVisitor v;
  c.visit(v);
  return v.keys;
}

}  // namespace agriloc::config
