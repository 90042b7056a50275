// The tile store's between-scan step and its lookups allocate nothing after start-up.

#include <gtest/gtest.h>

#include "agriloc/mapstore/map_compiler.hpp"
#include "agriloc/mapstore/tile_store.hpp"
#include "agriloc/mapstore/tiled_field.hpp"
#include "alloc_counter.hpp"
#include "mapstore_test_util.hpp"

namespace agriloc::mapstore {
namespace {

TEST(TileStoreAlloc, PrefetchAndLookupsAcrossTheMapDoNotAllocate) {
  test::TempDir dir;
  const OccupancyGrid g = test::plantation(1300, 900);
  io::write_map(g, dir.str(), "map");
  (void)compile_map(dir.file("map.yaml"), dir.file("map.agrimap"), CompileOptions{});
  TileStore store(AgrimapFile(dir.file("map.agrimap")), TileStore::slots_for(15.0, 0.05, 2));
  const TiledLikelihoodField field(store, amcl::LikelihoodFieldParams{});
  std::uint64_t loads = 0;
  double sum = 0.0;
  const agriloc::test::AllocCounter counter;
  for (int i = 0; i < 200; ++i) {  // a drive across the map with a second cluster behind it
    const Point2 centres[2] = {g.cell_center(6 * i, 450), g.cell_center(1299 - 6 * i, 200)};
    loads += store.prefetch(centres, 15.0).loaded;
    for (int k = 0; k < 500; ++k) sum += field.log_likelihood(6 * i + k % 40 - 20, 440 + k % 20);
    sum += field.ndt_distance_m(centres[0]);
  }
  EXPECT_EQ(counter.thread_allocations(), 0U);
  EXPECT_GT(loads, 10U);  // tiles really changed
  EXPECT_EQ(store.totals().faults, 0U);
  EXPECT_NE(sum, 0.0);
}

}  // namespace
}  // namespace agriloc::mapstore

namespace agriloc::mapstore {
namespace {

TEST(TileStoreAlloc, RequestCommitAndTheLoaderThreadDoNotAllocate) {
  test::TempDir dir;
  const OccupancyGrid g = test::plantation(1300, 900);
  io::write_map(g, dir.str(), "map");
  (void)compile_map(dir.file("map.yaml"), dir.file("map.agrimap"), CompileOptions{});
  TileStore store(AgrimapFile(dir.file("map.agrimap")), TileStore::slots_for(15.0, 0.05, 1), LoadMode::kThread);
  std::uint64_t loads = 0;
  const agriloc::test::AllocCounter counter;  // counts every thread, the loader's too
  for (int i = 0; i < 200; ++i) {
    const Point2 c[1] = {g.cell_center(6 * i, 450)};
    (void)store.request(c, 15.0);
    loads += store.commit().loaded;
    if (i % 20 == 0) store.wait_idle();
  }
  store.wait_idle();
  EXPECT_EQ(counter.process_allocations(), 0U);
  EXPECT_LE(loads, store.totals().loads);  // wait_idle() commits too
  EXPECT_GT(store.totals().loads, 10U);
}

}  // namespace
}  // namespace agriloc::mapstore
