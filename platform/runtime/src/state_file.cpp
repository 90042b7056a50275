#include "agriloc/runtime/state_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "agriloc/runtime/log.hpp"

namespace agriloc::runtime {
namespace {

constexpr const char* kHeader = "# agriloc pose state (written atomically by agrilocd)\n";
constexpr double kSymmetryTol = 1e-9;

tl::unexpected<StateFileError> fail(StateFileErrc c, std::string_view src, std::size_t line, const std::string& what) {
  std::string m;
  m.reserve(src.size() + what.size() + 24);
  m.append(src);
  if (line > 0) {
    char num[24];
    std::snprintf(num, sizeof(num), ":%zu", line);
    m.append(num);
  }
  m.append(": ");
  m.append(what);
  return tl::unexpected(StateFileError{c, std::move(m)});
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double& v) {
  s = trim(s);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc{} && p == s.data() + s.size() && std::isfinite(v);
}

bool parse_int(std::string_view s, std::int64_t& v) {
  s = trim(s);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc{} && p == s.data() + s.size();
}

}  // namespace

std::uint32_t crc32(std::string_view data) noexcept {
  std::uint32_t c = 0xFFFFFFFFu;
  for (const char ch : data) {
    c ^= static_cast<std::uint8_t>(ch);
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? (c >> 1) ^ 0xEDB88320u : c >> 1;
  }
  return c ^ 0xFFFFFFFFu;
}

std::size_t format_state(const SavedPose& p, char* out, std::size_t out_size) noexcept {
  const auto& c = p.cov;
  const int n = std::snprintf(out, out_size,
                              "%sversion: 1\nstamp_ns: %lld\nwritten_wall_ns: %lld\nx: %.17g\ny: %.17g\nyaw: %.17g\n"
                              "cov: [%.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g]\n",
                              kHeader, static_cast<long long>(p.stamp_ns), static_cast<long long>(p.written_wall_ns),
                              p.map_T_base.x, p.map_T_base.y, p.map_T_base.yaw, c[0], c[1], c[2], c[3], c[4], c[5],
                              c[6], c[7], c[8]);
  if (n <= 0 || static_cast<std::size_t>(n) >= out_size) return 0;
  const std::uint32_t crc = crc32(std::string_view(out, static_cast<std::size_t>(n)));
  const int m = std::snprintf(out + n, out_size - static_cast<std::size_t>(n), "checksum: %08x\n", crc);
  if (m <= 0 || static_cast<std::size_t>(n + m) >= out_size) return 0;
  return static_cast<std::size_t>(n + m);
}

tl::expected<SavedPose, StateFileError> parse_state(std::string_view text, std::string_view source) {
  SavedPose p;
  enum Key { kVersion, kStamp, kWall, kX, kY, kYaw, kCov, kCount };
  constexpr std::array<std::string_view, kCount> kKeys{"version", "stamp_ns", "written_wall_ns", "x", "y", "yaw", "cov"};
  std::array<bool, kCount> seen{};
  std::size_t line_no = 0;
  std::size_t pos = 0;
  bool have_checksum = false;
  while (pos < text.size()) {
    const std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) return fail(StateFileErrc::kCorrupt, source, line_no + 1, "truncated line (no newline)");
    const std::string_view line = text.substr(pos, eol - pos);
    const std::size_t line_start = pos;
    pos = eol + 1;
    ++line_no;
    if (have_checksum) return fail(StateFileErrc::kCorrupt, source, line_no, "data after the checksum line");
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    const std::size_t colon = t.find(':');
    if (colon == std::string_view::npos) return fail(StateFileErrc::kCorrupt, source, line_no, "expected 'key: value'");
    const std::string_view key = trim(t.substr(0, colon));
    const std::string_view val = trim(t.substr(colon + 1));
    if (key == "checksum") {
      for (std::size_t k = 0; k < kCount; ++k)
        if (!seen[k]) return fail(StateFileErrc::kCorrupt, source, line_no, "missing key '" + std::string(kKeys[k]) + "'");
      std::uint32_t want = 0;
      const auto [q, ec] = std::from_chars(val.data(), val.data() + val.size(), want, 16);
      if (ec != std::errc{} || q != val.data() + val.size() || val.size() != 8)
        return fail(StateFileErrc::kCorrupt, source, line_no, "checksum must be 8 hex digits");
      const std::uint32_t got = crc32(text.substr(0, line_start));
      if (got != want) {
        char m[80];
        std::snprintf(m, sizeof(m), "checksum mismatch (file says %08x, content is %08x)", want, got);
        return fail(StateFileErrc::kCorrupt, source, line_no, m);
      }
      have_checksum = true;
      continue;
    }
    std::size_t k = 0;
    while (k < kCount && kKeys[k] != key) ++k;
    if (k == kCount) return fail(StateFileErrc::kCorrupt, source, line_no, "unknown key '" + std::string(key) + "'");
    if (seen[k]) return fail(StateFileErrc::kCorrupt, source, line_no, "duplicate key '" + std::string(key) + "'");
    seen[k] = true;
    bool ok = true;
    std::int64_t iv = 0;
    switch (k) {
      case kVersion:
        ok = parse_int(val, iv) && iv == 1;
        if (!ok) return fail(StateFileErrc::kCorrupt, source, line_no, "unsupported version (want 1)");
        break;
      case kStamp: ok = parse_int(val, p.stamp_ns); break;
      case kWall: ok = parse_int(val, p.written_wall_ns); break;
      case kX: ok = parse_double(val, p.map_T_base.x); break;
      case kY: ok = parse_double(val, p.map_T_base.y); break;
      case kYaw:
        ok = parse_double(val, p.map_T_base.yaw) && std::abs(p.map_T_base.yaw) <= 4.0;
        break;
      case kCov: {
        if (val.size() < 2 || val.front() != '[' || val.back() != ']') {
          ok = false;
          break;
        }
        std::string_view rest = val.substr(1, val.size() - 2);
        for (std::size_t i = 0; i < 9 && ok; ++i) {
          const std::size_t comma = rest.find(',');
          const std::string_view item = i < 8 ? rest.substr(0, comma) : rest;
          if ((i < 8 && comma == std::string_view::npos) || (i == 8 && rest.find(',') != std::string_view::npos)) ok = false;
          else ok = parse_double(item, p.cov[i]);
          if (i < 8 && comma != std::string_view::npos) rest = rest.substr(comma + 1);
        }
        break;
      }
      default: break;
    }
    if (!ok) return fail(StateFileErrc::kCorrupt, source, line_no, "bad value for '" + std::string(key) + "'");
  }
  if (!have_checksum) return fail(StateFileErrc::kCorrupt, source, line_no, "incomplete file (no checksum line)");
  const auto& c = p.cov;
  for (int i = 0; i < 3; ++i) {
    if (c[static_cast<std::size_t>(i * 4)] < 0.0) return fail(StateFileErrc::kCorrupt, source, 0, "covariance has a negative variance");
    for (int j = i + 1; j < 3; ++j)
      if (std::abs(c[static_cast<std::size_t>(i * 3 + j)] - c[static_cast<std::size_t>(j * 3 + i)]) > kSymmetryTol)
        return fail(StateFileErrc::kCorrupt, source, 0, "covariance is not symmetric");
  }
  return p;
}

tl::expected<SavedPose, StateFileError> load_state_file(const std::string& path) {
  if (::access(path.c_str(), F_OK) != 0 && errno == ENOENT)
    return fail(StateFileErrc::kMissing, path, 0, "no saved pose yet");
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(StateFileErrc::kIo, path, 0, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return fail(StateFileErrc::kIo, path, 0, "read error");
  const std::string text = ss.str();
  if (text.size() > 4096) return fail(StateFileErrc::kCorrupt, path, 0, "file too large for a state file");
  return parse_state(text, path);
}

StateFileWriter::StateFileWriter(std::string path) : path_(std::move(path)) {
  tmp_path_ = path_ + ".tmp";
  const std::size_t slash = path_.rfind('/');
  dir_path_ = slash == std::string::npos ? "." : (slash == 0 ? "/" : path_.substr(0, slash));
}

int StateFileWriter::write(const SavedPose& pose) noexcept {
  char buf[1024];
  const std::size_t n = format_state(pose, buf, sizeof(buf));
  if (n == 0) return EOVERFLOW;
  const int fd = ::open(tmp_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return errno;
  std::size_t off = 0;
  while (off < n) {
    const ssize_t w = ::write(fd, buf + off, n - off);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      return e;
    }
    off += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    return e;
  }
  if (::close(fd) != 0) return errno;
  if (::rename(tmp_path_.c_str(), path_.c_str()) != 0) return errno;
  const int dfd = ::open(dir_path_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) return errno;
  const int rc = ::fsync(dfd);
  const int e = rc != 0 ? errno : 0;
  ::close(dfd);
  return e;
}

StartPose resolve_start_pose(const RuntimeParams& p, std::int64_t now_wall_ns) {
  StartPose s;
  std::string why;
  if (p.initialize_at_saved_pose && !p.state_file.empty()) {
    auto loaded = load_state_file(p.state_file);
    if (loaded) {
      const double age_s = static_cast<double>(now_wall_ns - loaded->written_wall_ns) * 1e-9;
      if (age_s <= p.saved_pose_max_age_s && age_s >= -60.0) {
        s.source = StartPoseSource::kSaved;
        s.map_T_base = loaded->map_T_base;
        s.cov = loaded->cov;
        char m[200];
        std::snprintf(m, sizeof(m), "resuming at saved pose (%.3f, %.3f, %.3f) from %s, saved %.0f s ago",
                      s.map_T_base.x, s.map_T_base.y, s.map_T_base.yaw, p.state_file.c_str(), age_s);
        s.reason = m;
        return s;
      }
      char m[160];
      std::snprintf(m, sizeof(m), "saved pose in %s is %.0f s old (saved_pose_max_age_s %.0f): not resumed",
                    p.state_file.c_str(), age_s, p.saved_pose_max_age_s);
      why = m;
    } else if (loaded.error().code != StateFileErrc::kMissing) {
      why = "saved pose rejected: " + loaded.error().message;
    } else {
      why = "no saved pose in " + p.state_file;
    }
  } else {
    why = "initialize_at_saved_pose is off";
  }
  if (p.global_localization) {
    s.source = StartPoseSource::kGlobal;
    s.reason = why + "; starting global localisation";
    return s;
  }
  s.source = StartPoseSource::kConfigured;
  s.map_T_base = {p.initial_pose[0], p.initial_pose[1], normalize_angle(p.initial_pose[2])};
  s.cov = {};
  for (std::size_t i = 0; i < 3; ++i) s.cov[i * 4] = p.initial_pose_std[i] * p.initial_pose_std[i];
  char m[120];
  std::snprintf(m, sizeof(m), "; starting at the configured initial pose (%.3f, %.3f, %.3f)", s.map_T_base.x,
                s.map_T_base.y, s.map_T_base.yaw);
  s.reason = why + m;
  return s;
}

}  // namespace agriloc::runtime
