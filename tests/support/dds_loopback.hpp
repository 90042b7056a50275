#pragma once
// Benchmarks that open Cyclone DDS run outside CTest (which sets
// CYCLONEDDS_URI for every test): without a configuration Cyclone would pick
// the machine's default interface and multicast. This keeps them on the
// repository's loopback-only configuration unless the caller chose one.
//
//   const bool kDdsOnLoopback = agriloc::test::pin_dds_to_loopback();  // namespace scope, before main

#include <cstdlib>

namespace agriloc::test {

/// Sets CYCLONEDDS_URI to config/cyclonedds-lo.xml unless it is already set. Returns true.
inline bool pin_dds_to_loopback() noexcept {
  ::setenv("CYCLONEDDS_URI", AGRILOC_LOOPBACK_DDS_URI, 0);
  return true;
}

}  // namespace agriloc::test
