// Fuzz target: the Lynx frame decoder and the odometry behind it. The input
// is a stream of 16-byte records (stamp delta, can_id, len, data); every frame
// is decoded, velocities are integrated, and the pose and covariance must stay
// finite whatever arrives.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "agriloc/can/lynx_decoder.hpp"
#include "agriloc/can/wheel_odometry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace agriloc;
  using namespace agriloc::can;
  const CanParams params;
  LynxDecoder decoder(params);
  WheelOdometry odometry(params);
  StampNs t = 1'700'000'000LL * kNsPerSecond;
  constexpr std::size_t kRecord = 16;
  for (std::size_t off = 0; off + kRecord <= size; off += kRecord) {
    const std::uint8_t* r = data + off;
    CanFrame f;
    std::int16_t dt_us = 0;
    std::memcpy(&dt_us, r, 2);
    t += static_cast<StampNs>(dt_us) * 1000;  // may go backwards: the odometry must cope
    f.stamp_ns = t;
    std::memcpy(&f.can_id, r + 2, 4);
    f.len = static_cast<std::uint8_t>(r[6] % 9);
    f.fd = (r[6] & 0x80) != 0;
    std::memcpy(f.data.data(), r + 8, 8);
    const LynxMessage m = decoder.feed(f);
    if (m.wheel < -1 || m.wheel >= kWheelCount) std::abort();
    if (m.is_velocity()) {
      if (!std::isfinite(m.velocity_radps) || std::abs(m.velocity_radps) > params.max_wheel_speed_radps) std::abort();
      OdometrySample s;
      if (odometry.add_velocity(m.wheel, m.stamp_ns, m.velocity_radps, s)) {
        if (!std::isfinite(s.odom_T_base.x) || !std::isfinite(s.odom_T_base.y) || !std::isfinite(s.odom_T_base.yaw)) {
          std::abort();
        }
        for (const double c : s.pose_cov) {
          if (!std::isfinite(c)) std::abort();
        }
      }
    } else if ((r[0] & 1U) != 0) {
      (void)odometry.update_time(t);
    }
  }
  if (decoder.counters().total != size / kRecord) std::abort();
  return 0;
}
