#include "agriloc/dds/ros_node.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "agriloc/dds/wire.hpp"

namespace agriloc::dds {

const char* lifecycle_label(LifecycleState s) noexcept {
  switch (s) {
    case LifecycleState::kUnconfigured: return "unconfigured";
    case LifecycleState::kInactive: return "inactive";
    case LifecycleState::kActive: return "active";
    case LifecycleState::kFinalized: return "finalized";
  }
  return "unknown";
}

bool Lifecycle::apply(std::uint8_t id, std::string_view label) noexcept {
  using S = LifecycleState;
  using T = LifecycleTransition;
  if (id == 0) {
    // By label, from the transitions available in the current state (rclcpp's rule).
    if (label == "configure") id = static_cast<std::uint8_t>(T::kConfigure);
    else if (label == "cleanup") id = static_cast<std::uint8_t>(T::kCleanup);
    else if (label == "activate") id = static_cast<std::uint8_t>(T::kActivate);
    else if (label == "deactivate") id = static_cast<std::uint8_t>(T::kDeactivate);
    else if (label == "shutdown") {
      switch (state_) {
        case S::kUnconfigured: id = static_cast<std::uint8_t>(T::kUnconfiguredShutdown); break;
        case S::kInactive: id = static_cast<std::uint8_t>(T::kInactiveShutdown); break;
        case S::kActive: id = static_cast<std::uint8_t>(T::kActiveShutdown); break;
        case S::kFinalized: return false;
      }
    } else {
      return false;
    }
  }
  struct Edge {
    T t;
    S from;
    S to;
  };
  static constexpr Edge kEdges[] = {
      {T::kConfigure, S::kUnconfigured, S::kInactive},  {T::kCleanup, S::kInactive, S::kUnconfigured},
      {T::kActivate, S::kInactive, S::kActive},         {T::kDeactivate, S::kActive, S::kInactive},
      {T::kUnconfiguredShutdown, S::kUnconfigured, S::kFinalized},
      {T::kInactiveShutdown, S::kInactive, S::kFinalized},
      {T::kActiveShutdown, S::kActive, S::kFinalized},
  };
  for (const Edge& e : kEdges) {
    if (static_cast<std::uint8_t>(e.t) == id && e.from == state_) {
      state_ = e.to;
      return true;
    }
  }
  return false;
}

namespace {

const char* state_text(LocalizationState s) noexcept {
  switch (s) {
    case LocalizationState::kUninitialized: return "uninitialized";
    case LocalizationState::kGlobal: return "global";
    case LocalizationState::kTracking: return "tracking";
    case LocalizationState::kAmbiguous: return "ambiguous";
    case LocalizationState::kLost: return "lost";
  }
  return "unknown";
}

char* mut(const char* s) noexcept { return const_cast<char*>(s); }

}  // namespace

RosDiagnostics::RosDiagnostics(std::string_view node_name) {
  const std::string prefix = std::string(node_name) + ": ";
  status_[0].name = prefix + "localization";
  status_[1].name = prefix + "laser scans";
  status_[2].name = prefix + "odometry";
  static constexpr char kHardwareId[] = "agriloc";
  for (std::size_t i = 0; i < kStatusCount; ++i) {
    Status& s = status_[i];
    diagnostic_msgs_msg_dds__DiagnosticStatus_& w = wire_[i];
    w.name = mut(s.name.c_str());
    w.message = s.message.data();
    w.hardware_id = mut(kHardwareId);
    w.values._buffer = s.kv.data();
    w.values._maximum = static_cast<std::uint32_t>(kMaxValues);
    w.values._length = 0;
    w.values._release = false;
    for (std::size_t k = 0; k < kMaxValues; ++k) s.kv[k].value = s.values[k].data();
  }
  msg_.status._buffer = wire_.data();
  msg_.status._maximum = static_cast<std::uint32_t>(kStatusCount);
  msg_.status._length = static_cast<std::uint32_t>(kStatusCount);
  msg_.status._release = false;
  static constexpr char kNoFrame[] = "";
  msg_.header.frame_id = mut(kNoFrame);
}

void RosDiagnostics::set(Status& s, const char* key, const char* fmt, ...) noexcept {
  if (s.count >= kMaxValues) return;  // a broken invariant of this file, not of input
  diagnostic_msgs_msg_dds__KeyValue_& kv = s.kv[s.count];
  kv.key = mut(key);  // string literals only
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(s.values[s.count].data(), kValueChars, fmt, ap);
  va_end(ap);
  ++s.count;
}

void RosDiagnostics::fill(StampNs stamp_ns, const LocalizationDiagnostics& d, const InputHealth& in,
                          LifecycleState lifecycle) noexcept {
  msg_.header.stamp = to_ros_time(stamp_ns);
  for (Status& s : status_) s.count = 0;

  // Localisation.
  Status& loc = status_[0];
  DiagLevel level = DiagLevel::kOk;
  const char* why = "tracking";
  switch (d.state) {
    case LocalizationState::kTracking: break;
    case LocalizationState::kUninitialized:
      level = DiagLevel::kWarn;
      why = "no initial pose yet";
      break;
    case LocalizationState::kGlobal:
      level = DiagLevel::kWarn;
      why = "global localisation, not converged";
      break;
    case LocalizationState::kAmbiguous:
      level = DiagLevel::kWarn;
      why = "ambiguous: several places fit the scans";
      break;
    case LocalizationState::kLost:
      level = DiagLevel::kError;
      why = "lost: the belief no longer explains the scans";
      break;
  }
  if (lifecycle != LifecycleState::kActive) {
    std::snprintf(loc.message.data(), kMessageChars, "%s (lifecycle %s: not publishing)", why,
                  lifecycle_label(lifecycle));
    if (level == DiagLevel::kOk) level = DiagLevel::kWarn;
  } else {
    std::snprintf(loc.message.data(), kMessageChars, "%s", why);
  }
  wire_[0].level = static_cast<std::uint8_t>(level);
  set(loc, "state", "%s", state_text(d.state));
  set(loc, "lifecycle", "%s", lifecycle_label(lifecycle));
  set(loc, "std_x_m", "%.3f", static_cast<double>(d.std_x_m));
  set(loc, "std_y_m", "%.3f", static_cast<double>(d.std_y_m));
  set(loc, "std_yaw_rad", "%.4f", static_cast<double>(d.std_yaw_rad));
  set(loc, "std_along_m", "%.3f", static_cast<double>(d.std_along_m));
  set(loc, "std_across_m", "%.3f", static_cast<double>(d.std_across_m));
  if (std::isnan(d.ndt_score)) set(loc, "ndt_score", "%s", "n/a");
  else set(loc, "ndt_score", "%.3f", static_cast<double>(d.ndt_score));
  set(loc, "observability_along", "%.3f", static_cast<double>(d.observability_along));
  set(loc, "observability_across", "%.3f", static_cast<double>(d.observability_across));
  set(loc, "candidates", "%u", static_cast<unsigned>(d.candidate_count));
  set(loc, "search_lead_nats", "%.2f", static_cast<double>(d.search_lead_nats));
  set(loc, "initial_pose_accepted", "%u", static_cast<unsigned>(d.initial_pose_accepted));
  set(loc, "initial_pose_rejected", "%u", static_cast<unsigned>(d.initial_pose_rejected));
  {
    // The daemon's integrity state (runtime::Integrity, DegradedInput bits).
    static constexpr const char* kIntegrity[] = {"tracking", "degraded", "lost", "global search"};
    const char* label = d.integrity < 4 ? kIntegrity[d.integrity] : "?";
    if (d.integrity == 1) {
      char inputs[40] = "";
      std::snprintf(inputs, sizeof inputs, "%s%s%s", (d.degraded_inputs & 1U) != 0 ? " odometry" : "",
                    (d.degraded_inputs & 2U) != 0 ? " laser" : "", (d.degraded_inputs & 4U) != 0 ? " clock" : "");
      set(loc, "integrity", "degraded:%s", inputs);
      if (level == DiagLevel::kOk) {
        level = DiagLevel::kWarn;
        wire_[0].level = static_cast<std::uint8_t>(level);
        std::snprintf(loc.message.data(), kMessageChars, "degraded (stale:%s): covariance inflated", inputs);
      }
    } else {
      set(loc, "integrity", "%s", label);
    }
    set(loc, "integrity_for_s", "%.2f", static_cast<double>(d.integrity_age_s));
  }

  // Laser scans.
  Status& scan = status_[1];
  wire_[1].level = static_cast<std::uint8_t>(in.scan_stale ? DiagLevel::kError : DiagLevel::kOk);
  if (in.scan_stale) {
    std::snprintf(scan.message.data(), kMessageChars, "no scan for %.1f s", in.scan_age_s);
  } else {
    std::snprintf(scan.message.data(), kMessageChars, "%.1f Hz", static_cast<double>(d.scan_rate_hz));
  }
  set(scan, "rate_hz", "%.2f", static_cast<double>(d.scan_rate_hz));
  set(scan, "age_s", "%.3f", in.scan_age_s);
  set(scan, "scans_processed", "%u", static_cast<unsigned>(d.scans_processed));
  set(scan, "scans_dropped", "%u", static_cast<unsigned>(d.scans_dropped));
  set(scan, "deadline_misses", "%u", static_cast<unsigned>(d.deadline_misses));

  // Odometry.
  Status& odom = status_[2];
  wire_[2].level = static_cast<std::uint8_t>(in.odom_stale ? DiagLevel::kWarn : DiagLevel::kOk);
  if (in.odom_stale) {
    std::snprintf(odom.message.data(), kMessageChars, "stale or degraded (last sample %.1f s ago)", in.odom_age_s);
  } else {
    std::snprintf(odom.message.data(), kMessageChars, "%.1f Hz", static_cast<double>(d.odom_rate_hz));
  }
  set(odom, "rate_hz", "%.2f", static_cast<double>(d.odom_rate_hz));
  set(odom, "age_s", "%.3f", in.odom_age_s);

  for (std::size_t i = 0; i < kStatusCount; ++i) wire_[i].values._length = status_[i].count;
}

}  // namespace agriloc::dds
