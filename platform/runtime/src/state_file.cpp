#include "agriloc/runtime/state_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "agriloc/runtime/log.hpp"

namespace agriloc::runtime {
namespace {

constexpr const char* kHeader = "# agriloc pose state (written atomically by agrilocd)\n";
constexpr double kSymmetryTol = 1e-9;
constexpr double kMaxCoordM = 1e7;
constexpr std::int8_t kOccupiedThreshold = 65;  ///< map_server's default occupied_thresh 0.65  ///< |x|, |y| beyond this is no map's coordinate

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
                              "%sversion: 2\nstamp_ns: %lld\ngood_wall_ns: %lld\nwritten_wall_ns: %lld\n"
                              "map_hash: %016llx\nx: %.17g\ny: %.17g\nyaw: %.17g\n"
                              "cov: [%.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g]\n",
                              kHeader, static_cast<long long>(p.stamp_ns),
                              static_cast<long long>(p.good_wall_ns != 0 ? p.good_wall_ns : p.written_wall_ns),
                              static_cast<long long>(p.written_wall_ns), static_cast<unsigned long long>(p.map_hash),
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
  enum Key { kVersion, kStamp, kGood, kWall, kHash, kX, kY, kYaw, kCov, kCount };
  constexpr std::array<std::string_view, kCount> kKeys{"version", "stamp_ns", "good_wall_ns", "written_wall_ns",
                                                       "map_hash",  "x",        "y",            "yaw",
                                                       "cov"};
  std::array<bool, kCount> seen{};
  std::int64_t version = 0;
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
      if (!seen[kVersion]) return fail(StateFileErrc::kCorrupt, source, line_no, "missing key 'version'");
      for (std::size_t k = 0; k < kCount; ++k) {
        const bool v2_only = k == kGood || k == kHash;
        if (version == 1 && v2_only && seen[k]) {
          return fail(StateFileErrc::kCorrupt, source, line_no, "key '" + std::string(kKeys[k]) + "' in a version 1 file");
        }
        if (!seen[k] && !(version == 1 && v2_only)) {
          return fail(StateFileErrc::kCorrupt, source, line_no, "missing key '" + std::string(kKeys[k]) + "'");
        }
      }
      if (version == 1) p.good_wall_ns = p.written_wall_ns;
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
        ok = parse_int(val, iv) && (iv == 1 || iv == 2);
        if (!ok) return fail(StateFileErrc::kCorrupt, source, line_no, "unsupported version (want 1 or 2)");
        version = iv;
        break;
      case kStamp: ok = parse_int(val, p.stamp_ns); break;
      case kGood: ok = parse_int(val, p.good_wall_ns); break;
      case kWall: ok = parse_int(val, p.written_wall_ns); break;
      case kHash: {
        const auto [q, ec] = std::from_chars(val.data(), val.data() + val.size(), p.map_hash, 16);
        ok = ec == std::errc{} && q == val.data() + val.size() && val.size() == 16;
        break;
      }
      case kX: ok = parse_double(val, p.map_T_base.x) && std::abs(p.map_T_base.x) <= kMaxCoordM; break;
      case kY: ok = parse_double(val, p.map_T_base.y) && std::abs(p.map_T_base.y) <= kMaxCoordM; break;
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

std::uint64_t map_hash(const OccupancyGrid& map) noexcept {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  const auto mix = [&h](const void* data, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 0x100000001b3ULL;
    }
  };
  const std::int64_t dims[2] = {map.width(), map.height()};
  const double geo[4] = {map.resolution(), map.origin().x, map.origin().y, map.origin().yaw};
  mix(dims, sizeof dims);
  mix(geo, sizeof geo);
  mix(map.data().data(), map.data().size());
  return h;
}

const char* to_string(PoseOnMap v) noexcept {
  switch (v) {
    case PoseOnMap::kOk: return "on the map";
    case PoseOnMap::kNotFinite: return "not finite";
    case PoseOnMap::kOffMap: return "off the map";
    case PoseOnMap::kUnknown: return "on an unknown cell";
    case PoseOnMap::kInObstacle: return "inside an obstacle";
  }
  return "?";
}

PoseOnMap check_pose_on_map(const OccupancyGrid& map, const Pose2& p) noexcept {
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.yaw)) return PoseOnMap::kNotFinite;
  if (map.empty() || !(map.resolution() > 0.0)) return PoseOnMap::kOffMap;
  const Point2 g = map.world_to_grid({p.x, p.y});
  if (!(g.x >= 0.0 && g.y >= 0.0 && g.x < map.width() && g.y < map.height())) return PoseOnMap::kOffMap;
  const int col = static_cast<int>(g.x);
  const int row = static_cast<int>(g.y);
  const int r = static_cast<int>(std::ceil(kObstacleClearanceM / map.resolution()));
  const double r2 = (kObstacleClearanceM / map.resolution()) * (kObstacleClearanceM / map.resolution());
  for (int dr = -r; dr <= r; ++dr) {
    for (int dc = -r; dc <= r; ++dc) {
      if (!map.in_bounds(col + dc, row + dr)) continue;
      // Distance from the pose to the nearest point of the cell, in cells.
      const double cx = std::max(0.0, std::abs(col + dc + 0.5 - g.x) - 0.5);
      const double cy = std::max(0.0, std::abs(row + dr + 0.5 - g.y) - 0.5);
      if (cx * cx + cy * cy > r2) continue;
      if (map.at(col + dc, row + dr) >= kOccupiedThreshold) return PoseOnMap::kInObstacle;
    }
  }
  if (map.at(col, row) < 0) return PoseOnMap::kUnknown;
  return PoseOnMap::kOk;
}

namespace {

StartPose resolve(const RuntimeParams& p, std::int64_t now_wall_ns, const OccupancyGrid* map) {
  StartPose s;
  std::string why;
  const bool use_configured = !p.global_localization;
  const Pose2 configured{p.initial_pose[0], p.initial_pose[1], p.initial_pose[2]};
  if (map != nullptr && use_configured) {
    const PoseOnMap v = check_pose_on_map(*map, configured);
    if (v != PoseOnMap::kOk && v != PoseOnMap::kUnknown) {
      const Point2 lo = map->cell_center(0, 0);
      const Point2 hi = map->cell_center(map->width() - 1, map->height() - 1);
      char m[320];
      std::snprintf(m, sizeof(m),
                    "daemon.initial_pose [%g, %g, %g] is %s (map %d x %d cells of %g m, cell centres from (%.2f, %.2f) "
                    "to (%.2f, %.2f)%s): set a pose on a free cell, or global_localization: true",
                    configured.x, configured.y, configured.yaw, to_string(v), map->width(), map->height(),
                    map->resolution(), lo.x, lo.y, hi.x, hi.y,
                    v == PoseOnMap::kInObstacle ? ", an occupied cell closer than 0.15 m" : "");
      throw std::runtime_error(m);
    }
  }
  if (p.initialize_at_saved_pose && !p.state_file.empty()) {
    auto loaded = load_state_file(p.state_file);
    if (loaded) {
      const double age_s = static_cast<double>(now_wall_ns - loaded->good_wall_ns) * 1e-9;
      const std::uint64_t want = map != nullptr ? map_hash(*map) : 0;
      const PoseOnMap on_map = map != nullptr ? check_pose_on_map(*map, loaded->map_T_base) : PoseOnMap::kOk;
      char m[240];
      if (age_s > p.saved_pose_max_age_s || age_s < -kMaxFutureAgeS) {
        std::snprintf(m, sizeof(m), "saved pose in %s is %.0f s old (since it was good; saved_pose_max_age_s %.0f): not resumed",
                      p.state_file.c_str(), age_s, p.saved_pose_max_age_s);
        why = m;
      } else if (map != nullptr && loaded->map_hash != 0 && loaded->map_hash != want) {
        std::snprintf(m, sizeof(m), "saved pose in %s belongs to another map (hash %016llx, this map %016llx): not resumed",
                      p.state_file.c_str(), static_cast<unsigned long long>(loaded->map_hash),
                      static_cast<unsigned long long>(want));
        why = m;
      } else if (on_map != PoseOnMap::kOk) {
        std::snprintf(m, sizeof(m), "saved pose (%.3f, %.3f, %.3f) in %s is %s: not resumed", loaded->map_T_base.x,
                      loaded->map_T_base.y, loaded->map_T_base.yaw, p.state_file.c_str(), to_string(on_map));
        why = m;
      } else {
        s.source = StartPoseSource::kSaved;
        s.map_T_base = loaded->map_T_base;
        s.cov = loaded->cov;
        std::snprintf(m, sizeof(m), "resuming at saved pose (%.3f, %.3f, %.3f) from %s, good %.0f s ago%s",
                      s.map_T_base.x, s.map_T_base.y, s.map_T_base.yaw, p.state_file.c_str(), age_s,
                      map != nullptr && loaded->map_hash == 0 ? " (file without map hash)" : "");
        s.reason = m;
        return s;
      }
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
  char m[160];
  std::snprintf(m, sizeof(m), "; starting at the configured initial pose (%.3f, %.3f, %.3f)%s", s.map_T_base.x,
                s.map_T_base.y, s.map_T_base.yaw,
                map != nullptr && check_pose_on_map(*map, configured) == PoseOnMap::kUnknown ? " (on an unknown cell)"
                                                                                              : "");
  s.reason = why + m;
  return s;
}

}  // namespace

StartPose resolve_start_pose(const RuntimeParams& p, std::int64_t now_wall_ns) { return resolve(p, now_wall_ns, nullptr); }

StartPose resolve_start_pose(const RuntimeParams& p, std::int64_t now_wall_ns, const OccupancyGrid& map) {
  return resolve(p, now_wall_ns, &map);
}

}  // namespace agriloc::runtime
