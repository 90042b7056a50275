#pragma once
// Internal to agriloc_config: the formatting helpers, range checks and the
// checking visitor base shared by the loader (config_load.cpp), validate()
// (config_validate.cpp) and the dumper (config_dump.cpp).

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <map>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "agriloc/config/config.hpp"

namespace agriloc::config::detail {

// ---------------------------------------------------------------------------
// Formatting helpers
// ---------------------------------------------------------------------------

inline std::string fmt_real(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

/// A real as YAML that reads back exactly and reads as a real ("2.0", not "2").
inline std::string yaml_real(double v) {
  std::string s = fmt_real(v);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

inline std::string yaml_string(std::string_view s) {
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

inline std::string join(std::span<const std::string_view> items, std::string_view sep) {
  std::string out;
  for (const auto& i : items) {
    if (!out.empty()) out += sep;
    out += i;
  }
  return out;
}

/// Printable, bounded copy of user text for messages.
inline std::string shown(std::string_view s) {
  constexpr std::size_t kMax = 60;
  std::string out(s.substr(0, kMax));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) == 0x7f) c = '?';
  }
  if (s.size() > kMax) out += "...";
  return out;
}

inline bool parse_real(std::string_view s, double& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, v, std::chars_format::general);
  return r.ec == std::errc{} && r.ptr == e;
}

enum class IntParse { kOk, kNotInt, kOverflow };

inline IntParse parse_int(std::string_view s, std::int64_t& v) {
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
inline std::string key_path(const std::vector<std::string>& sections, std::string_view key) {
  std::string out;
  for (const auto& s : sections) {
    out += s;
    out += '.';
  }
  out += key;
  return out;
}

inline std::string location(const std::string& source, int line) {
  return line > 0 ? source + ":" + std::to_string(line) : source;
}

// ---------------------------------------------------------------------------
// Range checks shared by the loader and validate()
// ---------------------------------------------------------------------------

// GCC 12 reports a false -Wrestrict inside std::operator+(const char*, std::string&&)
// for these where they are not inlined into their callers.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
inline std::string range_text(double lo, double hi) { return "[" + fmt_real(lo) + ", " + fmt_real(hi) + "]"; }
inline std::string range_text(std::int64_t lo, std::int64_t hi) {
  return "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

/// "" if fine, else the problem ("value 12 out of range [0, 10]").
inline std::string check_real(double v, const std::string& text, double lo, double hi) {
  if (!std::isfinite(v)) return "value " + text + " is not a finite number";
  if (v < lo || v > hi) return "value " + text + " out of range " + range_text(lo, hi);
  return "";
}

inline std::string check_int(std::int64_t v, std::int64_t lo, std::int64_t hi) {
  if (v < lo || v > hi) return "value " + std::to_string(v) + " out of range " + range_text(lo, hi);
  return "";
}

inline std::string check_choice(const std::string& v, std::span<const std::string_view> allowed) {
  if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return "";
  std::vector<std::string> cands(allowed.begin(), allowed.end());
  const std::string near = nearest_name(v, cands);
  return "value '" + shown(v) + "' is not one of [" + join(allowed, ", ") + "]" +
         (near.empty() ? "" : " (did you mean '" + near + "'?)");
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
    add(line, location(source_, line) + ": key '" + shown_key(paths[at]) + "': " + std::string(what) + values);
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
  /// The name a key path is shown under (a nav2 file shows its own names).
  [[nodiscard]] virtual std::string shown_key(const std::string& path) const { return path; }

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

}  // namespace agriloc::config::detail
