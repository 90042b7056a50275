// The fake serving a real CARMEN log (MIT CSAIL, 361-beam FLASER) through
// io::CarmenReader, read back by the driver over TCP loopback: every scan the
// driver delivers equals the log's scan resampled onto the UTM-30LX steps.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "agriloc/io/carmen.hpp"
#include "agriloc/scip/driver.hpp"
#include "agriloc/scip/fake.hpp"

namespace agriloc::scip {
namespace {

TEST(ScipLogReplay, ServesCarmenLogScansExactly) {
  const std::string path = std::string(AGRILOC_SHARED_DIR) + "/data/mit-csail/mit-csail.clf";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path << " (set -DAGRILOC_SHARED_DIR)";
  io::CarmenReader reader(path, io::LogParams{});
  std::vector<LaserScan> scans;
  io::CarmenRecord rec;
  while (scans.size() < 40 && reader.next(rec)) {
    if (rec.is_laser()) scans.push_back(rec.scan);
  }
  ASSERT_EQ(scans.size(), 40u);
  ScanListProvider provider(scans);
  FakeConfig cfg;
  cfg.speed = 4.0;
  FakeHokuyo fake(cfg, provider, monotonic_now_ns());
  FakeServer server(fake, FakeServerConfig{});
  std::string err;
  ASSERT_TRUE(server.start(err)) << err;
  ScipParams p;
  p.transport = TransportKind::kTcp;
  p.host = "127.0.0.1";
  p.port = server.port();
  p.timeout_s = 0.3;
  ScipDriver d(p, nullptr);
  static DriverScan out;
  static FakeScan want;
  int got = 0;
  int matched = 0;
  for (int i = 0; i < 200 && got < 20; ++i) {
    if (!d.poll(out, 50)) continue;
    ++got;
    // Which log scan is it? Scans are served in order from the first.
    for (std::size_t k = 0; k < scans.size(); ++k) {
      laser_scan_to_fake(scans[k], want);
      bool same = true;
      for (int s = 0; s < kMaxSteps && same; ++s) {
        const std::uint32_t v = want.range_mm[static_cast<std::size_t>(s)];
        const float r = out.scan.ranges_m[static_cast<std::size_t>(s)];
        same = v >= 23 ? std::fabs(r - static_cast<float>(v) * 1e-3f) < 1e-6f : !std::isfinite(r);
      }
      if (same) {
        EXPECT_EQ(static_cast<int>(k), matched) << "log scans out of order";
        ++matched;
        break;
      }
    }
  }
  EXPECT_EQ(got, 20);
  EXPECT_EQ(matched, 20);
  server.stop();
}

}  // namespace
}  // namespace agriloc::scip
