#include "agriloc/daemon/report.hpp"

#include <cstdio>

#include "agriloc/runtime/supervisor.hpp"

namespace agriloc::daemon {

std::string format_report(const DaemonReport& r) {
  using ull = unsigned long long;
  std::string out;
  char buf[512];
  auto line = [&](const char* fmt, auto... args) {
    std::snprintf(buf, sizeof(buf), fmt, args...);
    out += buf;
  };
  auto lat = [&](const char* name, const LatencyReport& l) {
    line("%-28s p50 %.3f  p99 %.3f  p99.9 %.3f  max %.3f  (n=%llu)\n", name, l.p50_ms, l.p99_ms, l.p999_ms,
         l.max_ms, static_cast<ull>(l.count));
  };
  line("scans: received %llu, processed %llu, queue dropped %llu, merger dropped %llu\n",
       static_cast<ull>(r.scans_received), static_cast<ull>(r.scans_processed), static_cast<ull>(r.scan_queue_dropped),
       static_cast<ull>(r.merger_late_scans));
  line("odometry: received %llu, queue rejected %llu, out of order %llu; per scan: interpolated %llu, "
       "extrapolated %llu, stale %llu\n",
       static_cast<ull>(r.odom_received), static_cast<ull>(r.odom_queue_rejected),
       static_cast<ull>(r.merger_out_of_order_odom), static_cast<ull>(r.odom_interpolated),
       static_cast<ull>(r.odom_extrapolated), static_cast<ull>(r.odom_stale));
  out += r.input_skipped;
  line("integrity: poses tracking %llu, degraded %llu (stale odometry, covariance inflated), lost %llu, "
       "global search %llu\n",
       static_cast<ull>(r.integrity_scans[0]), static_cast<ull>(r.integrity_scans[1]),
       static_cast<ull>(r.integrity_scans[2]), static_cast<ull>(r.integrity_scans[3]));
  lat("scan-to-pose latency [ms]:", r.latency);
  lat("  stage driver [ms]:", r.stage_driver);
  lat("  stage handoff [ms]:", r.stage_handoff);
  lat("  stage merge [ms]:", r.stage_merge);
  lat("  stage compute [ms]:", r.compute);
  lat("    with filter update:", r.compute_filter_update);
  lat("    without:", r.compute_no_filter_update);
  lat("  after the pose (filter update) [ms]:", r.stage_finish);
  lat("  stage publish [ms]:", r.stage_publish);
  lat("first byte to published [ms]:", r.end_to_end);
  lat("scan arrival vs predicted [ms]:", r.arrival_jitter);
  line("scans taken > 0.5 ms after arriving while the estimator spun for them (its CPU did not run: host steal): "
       "%llu, worst %.3f ms\n",
       static_cast<ull>(r.spin_stalls), r.spin_stall_max_ms);
  line("slow scans (> 1 ms): %llu, mean handoff %.3f merge %.3f compute %.3f ms; %llu filter updates, %llu NDT\n",
       static_cast<ull>(r.slow.count), r.slow.handoff_ms, r.slow.merge_ms, r.slow.compute_ms,
       static_cast<ull>(r.slow.filter_updates), static_cast<ull>(r.slow.ndt_runs));
  line("poses queued before their filter update: %llu (the update ran after, not in the latency); "
       "late corrections %llu\n",
       static_cast<ull>(r.early_poses), static_cast<ull>(r.late_corrections));
  line("estimator thread after start: %llu minor / %llu major page faults, %llu involuntary / %llu voluntary "
       "context switches\n",
       static_cast<ull>(r.estimator_minor_faults), static_cast<ull>(r.estimator_major_faults),
       static_cast<ull>(r.estimator_involuntary_switches), static_cast<ull>(r.estimator_voluntary_switches));
  line("deadline misses %llu; degraded scans %llu (fewer beams %llu, particle cap %llu, NDT skipped %llu), "
       "steps up %llu / down %llu, max level %d, final level %d\n",
       static_cast<ull>(r.deadline_misses), static_cast<ull>(r.degraded_scans), static_cast<ull>(r.beam_reduced_scans),
       static_cast<ull>(r.particle_limited_scans), static_cast<ull>(r.ndt_skipped_scans),
       static_cast<ull>(r.degrade_steps_up), static_cast<ull>(r.degrade_steps_down), r.degrade_max_level,
       r.final_degrade_level);
  line("scans per level 0..4: %llu %llu %llu %llu %llu; mean particles %.0f %.0f %.0f %.0f %.0f\n",
       static_cast<ull>(r.scans_at_level[0]), static_cast<ull>(r.scans_at_level[1]),
       static_cast<ull>(r.scans_at_level[2]), static_cast<ull>(r.scans_at_level[3]),
       static_cast<ull>(r.scans_at_level[4]), r.mean_particles_at_level[0], r.mean_particles_at_level[1],
       r.mean_particles_at_level[2], r.mean_particles_at_level[3], r.mean_particles_at_level[4]);
  line("scan lost events %llu, recovered %llu; odom stale events %llu\n", static_cast<ull>(r.scan_lost_events),
       static_cast<ull>(r.scan_recovered_events), static_cast<ull>(r.odom_stale_events));
  line("watchdog pings %llu; state file writes %llu; poses written %llu; final state %s\n",
       static_cast<ull>(r.watchdog_pings), static_cast<ull>(r.state_file_writes), static_cast<ull>(r.poses_written),
       runtime::state_name(r.final_state));
  line("allocations after start-up: scip %llu, can %llu, estimator %llu, publish %llu\n",
       static_cast<ull>(r.allocations_after_start[0]), static_cast<ull>(r.allocations_after_start[1]),
       static_cast<ull>(r.allocations_after_start[2]), static_cast<ull>(r.allocations_after_start[3]));
  if (r.helper_running)
    line("est-helper: %llu sensor updates shared, it ran %llu of %llu chunks; estimator waited > 0.1 ms for it "
         "%llu times, longest %.3f ms; allocations after start-up %llu\n",
         static_cast<ull>(r.helper_jobs), static_cast<ull>(r.helper_chunks), static_cast<ull>(r.helper_chunks_total),
         static_cast<ull>(r.helper_long_waits), r.helper_max_wait_ms, static_cast<ull>(r.helper_allocations_after_start));
  else
    line("est-helper: off (AMCL's sensor update on the estimator)\n");
  line("peak RSS (VmHWM) %.1f MiB\n", static_cast<double>(r.vm_hwm_kib) / 1024.0);
  line("dds: particle clouds published %llu, dropped %llu; diagnostics %llu\n",
       static_cast<ull>(r.particle_clouds_published), static_cast<ull>(r.particle_clouds_dropped),
       static_cast<ull>(r.diagnostics_published));
  return out;
}

}  // namespace agriloc::daemon
