#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "agriloc/amcl/likelihood_field.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/mapstore/agrimap_file.hpp"
#include "agriloc/mapstore/map_compiler.hpp"
#include "agriloc/mapstore/map_source.hpp"
#include "agriloc/mapstore/tile_store.hpp"
#include "agriloc/mapstore/tiled_field.hpp"
#include "agriloc/ndt/ndt_map.hpp"
#include "mapstore_test_util.hpp"

namespace agriloc::mapstore {
namespace {

using test::TempDir;

struct Compiled {
  OccupancyGrid grid;
  std::string yaml;
  std::string agrimap;
};

// 700 x 560 cells: 3 x 3 tiles, the last column/row partial, a trunk-free top band.
Compiled compile_plantation(const TempDir& dir, CompileOptions o = {}) {
  Compiled c;
  c.grid = test::plantation(700, 560);
  io::write_map(c.grid, dir.str(), "map");
  c.yaml = dir.file("map.yaml");
  c.agrimap = dir.file("map.agrimap");
  (void)compile_map(c.yaml, c.agrimap, o);
  c.grid = io::load_map(c.yaml, 100'000'000);  // what write_map round-trips to
  return c;
}

void expect_open_error(const std::string& path, const std::string& what) {
  try {
    const AgrimapFile f(path);
    ADD_FAILURE() << "opened " << path << ", expected: " << what;
  } catch (const io::IoError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind(path + ": ", 0), 0U) << m;
    EXPECT_NE(m.find(what), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;  // one line
  }
}

TEST(Format, Crc32cOfTheCheckString) {
  const char* s = "123456789";
  EXPECT_EQ(crc32c({reinterpret_cast<const std::uint8_t*>(s), 9}), 0xE3069283U);
}

TEST(Format, SourceHashDoesNotDependOnChunking) {
  std::vector<std::uint8_t> b(1000);
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<std::uint8_t>(i * 37 + 11);
  SourceHasher whole;
  whole.update(b);
  SourceHasher parts;
  for (std::size_t i = 0; i < b.size(); i += 13) parts.update(std::span(b).subspan(i, std::min<std::size_t>(13, b.size() - i)));
  EXPECT_EQ(whole.digest(), parts.digest());
  b[500] ^= 1U;
  SourceHasher changed;
  changed.update(b);
  EXPECT_NE(changed.digest(), whole.digest());
}

TEST(PgmRowReader, StreamsTheSameRowsAsTheWholeImageReader) {
  TempDir dir;
  io::write_map(test::plantation(300, 200), dir.str(), "m");
  const io::GrayImage img = io::read_pgm(dir.file("m.pgm"), 1'000'000);
  std::size_t observed = 0;
  io::PgmRowReader r(dir.file("m.pgm"), [&](std::span<const std::uint8_t> b) { observed += b.size(); });
  ASSERT_EQ(r.width(), img.width);
  ASSERT_EQ(r.height(), img.height);
  std::vector<std::uint8_t> row(static_cast<std::size_t>(r.width()));
  for (int i = 0; i < r.height(); ++i) {
    r.read_row(row);
    ASSERT_EQ(0, std::memcmp(row.data(), img.pixels.data() + static_cast<std::size_t>(i) * row.size(), row.size()));
  }
  r.finish();
  EXPECT_EQ(observed, std::filesystem::file_size(dir.file("m.pgm")));
  EXPECT_THROW(r.read_row(row), io::IoError);
}

TEST(PgmRowReader, TruncatedRasterNamesTheFile) {
  TempDir dir;
  test::write_bytes(dir.file("t.pgm"), "P5\n4 3\n255\n0123456789");
  io::PgmRowReader r(dir.file("t.pgm"));
  std::vector<std::uint8_t> row(4);
  r.read_row(row);
  r.read_row(row);
  try {
    r.read_row(row);
    ADD_FAILURE();
  } catch (const io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("t.pgm"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("truncated raster"), std::string::npos);
  }
}

TEST(Compile, DecodesBackToTheSameGrid) {
  TempDir dir;
  const Compiled c = compile_plantation(dir);
  const OccupancyGrid back = load_occupancy(c.agrimap, 100'000'000);
  EXPECT_EQ(back.width(), c.grid.width());
  EXPECT_EQ(back.height(), c.grid.height());
  EXPECT_EQ(back.resolution(), c.grid.resolution());
  EXPECT_EQ(back.origin().x, c.grid.origin().x);
  EXPECT_EQ(back.origin().y, c.grid.origin().y);
  EXPECT_EQ(back.data(), c.grid.data());
  const AgrimapFile f(c.agrimap);
  EXPECT_EQ(f.header().tiles_x, 3U);
  EXPECT_EQ(f.header().tiles_y, 3U);
  EXPECT_LT(f.header().stored_tiles, 9U);  // the trunk-free top band is stored as nothing
  EXPECT_NO_THROW(f.verify_tiles());
  EXPECT_THROW((void)load_occupancy(c.agrimap, 1000), io::IoError);
}

TEST(Compile, YamlPathLoadsAsBefore) {
  TempDir dir;
  const Compiled c = compile_plantation(dir);
  EXPECT_EQ(load_occupancy(c.yaml, 100'000'000).data(), io::load_map(c.yaml, 100'000'000).data());
}

TEST(TiledField, EqualsTheDenseLikelihoodAndNdtFieldsEverywhere) {
  TempDir dir;
  const Compiled c = compile_plantation(dir);
  TileStore store(AgrimapFile(c.agrimap), 9);
  const Point2 centre[1] = {c.grid.cell_center(350, 280)};
  const PrefetchStats st = store.prefetch(centre, 100.0);
  EXPECT_EQ(st.overflow, 0U);
  EXPECT_EQ(st.faults, 0U);
  for (const double max_dist : {2.0, 0.5, 2.55}) {
    amcl::LikelihoodFieldParams p;
    p.max_dist_m = max_dist;
    const amcl::LikelihoodField dense(c.grid, p);
    const TiledLikelihoodField tiled(store, p);
    for (int r = -3; r < c.grid.height() + 3; ++r) {
      for (int col = -3; col < c.grid.width() + 3; ++col) {
        ASSERT_EQ(tiled.log_likelihood(col, r), dense.log_likelihood(col, r)) << col << "," << r;
        ASSERT_EQ(tiled.distance_m(col, r), dense.distance_m(col, r)) << col << "," << r;
      }
    }
  }
  const ndt::NdtMap ndt(c.grid, ndt::NdtParams{});
  const TiledLikelihoodField tiled(store, amcl::LikelihoodFieldParams{});
  for (int r = 0; r < c.grid.height(); r += 3) {
    for (int col = 0; col < c.grid.width(); col += 3) {
      const Point2 p = c.grid.cell_center(col, r);
      ASSERT_EQ(tiled.ndt_distance_m(p), ndt.distance_m(p)) << col << "," << r;
    }
  }
  EXPECT_EQ(tiled.ndt_distance_m(Point2{-1000.0, 0.0}), ndt.distance_m(Point2{-1000.0, 0.0}));
}

TEST(TiledField, RefusesACapBelowTheLikelihoodMaxDistance) {
  TempDir dir;
  CompileOptions o;
  o.distance_cap_m = 1.0;
  const Compiled c = compile_plantation(dir, o);
  const TileStore store(AgrimapFile(c.agrimap), 4);
  amcl::LikelihoodFieldParams p;
  p.max_dist_m = 2.0;
  EXPECT_THROW(TiledLikelihoodField(store, p), io::IoError);
  p.max_dist_m = 1.0;
  EXPECT_NO_THROW(TiledLikelihoodField(store, p));
}

TEST(TileStore, KeepsOnlyTheTilesAroundTheCentres) {
  TempDir dir;
  const Compiled c = compile_plantation(dir);
  TileStore store(AgrimapFile(c.agrimap), 9);
  const double tile_m = kTileCells * c.grid.resolution();
  // A 1 m disc in the middle of tile (0, 0) touches that tile only.
  const Point2 a[1] = {c.grid.cell_center(128, 128)};
  PrefetchStats st = store.prefetch(a, 1.0);
  EXPECT_EQ(st.loaded, 1U);
  EXPECT_EQ(store.resident(), 1U);
  EXPECT_TRUE(store.exact(10, 10));
  EXPECT_FALSE(store.exact(300, 10));
  EXPECT_EQ(store.key(300, 10), store.saturated_key());  // not resident: saturated, unknown
  EXPECT_EQ(store.occupancy(300, 10), -1);
  // Move to tile (1, 0): (0, 0) is evicted.
  const Point2 b[1] = {c.grid.cell_center(384, 128)};
  st = store.prefetch(b, 1.0);
  EXPECT_EQ(st.loaded, 1U);
  EXPECT_EQ(st.evicted, 1U);
  EXPECT_FALSE(store.exact(10, 10));
  EXPECT_TRUE(store.exact(300, 10));
  EXPECT_EQ(store.occupancy(300, 10), c.grid.at(300, 10));
  // The same centre again: nothing to do.
  st = store.prefetch(b, 1.0);
  EXPECT_EQ(st.loaded + st.evicted, 0U);
  // A pool of 2 cannot hold a disc over four tiles: the overflow is counted.
  TileStore small(AgrimapFile(c.agrimap), 2);
  const Point2 corner[1] = {c.grid.cell_center(256, 256)};
  st = small.prefetch(corner, 0.5 * tile_m);
  EXPECT_EQ(small.resident(), 2U);
  EXPECT_EQ(st.wanted, 4U);
  EXPECT_EQ(st.overflow, 2U);
  EXPECT_EQ(TileStore::slots_for(42.8, 0.05, 1), 64U);  // (ceil(85.6 / 12.8) + 1)^2
}

TEST(TileStore, ACorruptTileIsACountedFaultNotACrash) {
  TempDir dir;
  const Compiled c = compile_plantation(dir);
  std::string b = test::read_bytes(c.agrimap);
  const AgrimapFile f0(c.agrimap);
  const IndexEntry& e = f0.entry(0);
  ASSERT_EQ(e.kind, TileKind::kZstd);
  b[static_cast<std::size_t>(e.offset) + e.stored_bytes / 2] ^= 0x40;
  test::write_bytes(c.agrimap, b);
  TileStore store(AgrimapFile(c.agrimap), 9);  // opening does not read tiles
  const Point2 a[1] = {c.grid.cell_center(128, 128)};
  const PrefetchStats st = store.prefetch(a, 1.0);
  EXPECT_EQ(st.faults, 1U);
  EXPECT_EQ(st.loaded, 0U);
  EXPECT_EQ(store.key(128, 128), store.saturated_key());
  EXPECT_THROW(store.file().verify_tiles(), io::IoError);
}

TEST(Open, RejectsCorruptTruncatedForeignAndOtherVersionFilesInOneLine) {
  TempDir dir;
  const Compiled c = compile_plantation(dir);
  const std::string good = test::read_bytes(c.agrimap);
  const std::string p = dir.file("bad.agrimap");
  const auto with = [&](std::string bytes) {
    test::write_bytes(p, bytes);
    return p;
  };
  expect_open_error(with(good.substr(0, 100)), "truncated");
  expect_open_error(with(good.substr(0, good.size() - 1)), "truncated");
  expect_open_error(with(good + "x"), "trailing bytes");
  expect_open_error(with(""), "truncated");
  expect_open_error(with("P5\n3 3\n255\n012345678xxxxxxxxxxxxxxxxxxxx"), "not an .agrimap");
  std::string h = good;
  h[40] ^= 0x01;  // resolution bits
  expect_open_error(with(h), "header checksum");
  // Another format version, with a valid header checksum.
  std::array<std::uint8_t, kHeaderBytes> head{};
  std::memcpy(head.data(), good.data(), kHeaderBytes);
  Header hd = decode_header(head);
  hd.version = 2;
  encode_header(hd, head);
  std::string v = good;
  std::memcpy(v.data(), head.data(), kHeaderBytes);
  expect_open_error(with(v), "format version 2");
  std::string idx = good;
  idx[idx.size() - 5] ^= 0x10;
  expect_open_error(with(idx), "tile index checksum");
  expect_open_error(dir.file("missing.agrimap"), "cannot open");
}

TEST(Open, ChecksTheSourceIdentity) {
  TempDir dir;
  const Compiled c = compile_plantation(dir);
  const AgrimapFile f(c.agrimap);
  const SourceId id = hash_map_source(c.yaml);
  EXPECT_NO_THROW(f.check_source(id.hash, id.bytes, c.yaml));
  OccupancyGrid other = c.grid;
  other.set(300, 300, OccupancyGrid::kOccupied);
  io::write_map(other, dir.str(), "other");
  const SourceId oid = hash_map_source(dir.file("other.yaml"));
  try {
    f.check_source(oid.hash, oid.bytes, dir.file("other.yaml"));
    ADD_FAILURE();
  } catch (const io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("another source"), std::string::npos);
  }
}

TEST(Cache, CompilesOnceAndAgainWhenTheSourceChanges) {
  TempDir dir;
  io::write_map(test::plantation(400, 300), dir.str(), "map");
  const std::string yaml = dir.file("map.yaml");
  ResolvedMap r = resolve_compiled_map(yaml, CompileOptions{});
  EXPECT_TRUE(r.compiled);
  EXPECT_TRUE(r.from_cache);
  EXPECT_EQ(r.agrimap, dir.file("map.agrimap"));
  r = resolve_compiled_map(yaml, CompileOptions{});
  EXPECT_FALSE(r.compiled);
  // Another cap: recompiled.
  CompileOptions o;
  o.distance_cap_m = 3.0;
  EXPECT_TRUE(resolve_compiled_map(yaml, o).compiled);
  EXPECT_FALSE(resolve_compiled_map(yaml, o).compiled);
  // One pixel changed: recompiled.
  std::string pgm = test::read_bytes(dir.file("map.pgm"));
  pgm[pgm.size() - 10] = 0;
  test::write_bytes(dir.file("map.pgm"), pgm);
  EXPECT_TRUE(resolve_compiled_map(yaml, o).compiled);
  // A corrupt cache: recompiled, not an error.
  std::string cached = test::read_bytes(r.agrimap);
  cached[50] ^= 1;
  test::write_bytes(r.agrimap, cached);
  EXPECT_TRUE(resolve_compiled_map(yaml, o).compiled);
  EXPECT_NO_THROW(AgrimapFile(r.agrimap).verify_tiles());
  // An .agrimap path is used as is.
  const ResolvedMap direct = resolve_compiled_map(r.agrimap, o);
  EXPECT_FALSE(direct.compiled);
  EXPECT_FALSE(direct.from_cache);
}

TEST(Cache, UnwritableFolderUsesXdgCacheHome) {
  TempDir dir;
  ::setenv("XDG_CACHE_HOME", dir.str().c_str(), 1);
  const std::string p = cache_path_for("/nonexistent-folder/site/map.yaml");
  EXPECT_EQ(p.rfind(dir.str() + "/agriloc/map-", 0), 0U) << p;
  EXPECT_NE(p, cache_path_for("/nonexistent-folder/other/map.yaml"));
  ::unsetenv("XDG_CACHE_HOME");
}

}  // namespace
}  // namespace agriloc::mapstore

namespace agriloc::mapstore {
namespace {

TEST(TileStoreThread, TheLoaderFillsThePoolAndCommitPublishes) {
  test::TempDir dir;
  const OccupancyGrid g = test::plantation(1300, 900);
  io::write_map(g, dir.str(), "map");
  (void)compile_map(dir.file("map.yaml"), dir.file("map.agrimap"), CompileOptions{});
  TileStore inline_store(AgrimapFile(dir.file("map.agrimap")), 64);
  TileStore store(AgrimapFile(dir.file("map.agrimap")), 9, LoadMode::kThread);
  const TiledLikelihoodField field(store, amcl::LikelihoodFieldParams{});
  const TiledLikelihoodField reference(inline_store, amcl::LikelihoodFieldParams{});
  const Point2 everything[1] = {g.cell_center(650, 450)};
  (void)inline_store.prefetch(everything, 1000.0);
  std::uint64_t published = 0;
  for (int i = 0; i < 40; ++i) {
    const Point2 c[1] = {g.cell_center(100 + 28 * i, 300)};
    (void)store.request(c, 10.0);
    published += store.commit().loaded;
    store.wait_idle();  // the test checks the settled pool; the estimator would just go on
    EXPECT_LE(store.resident(), 9U);
    int col = 0;
    int row = 0;
    store.world_to_cell(c[0], col, row);
    for (int dr = -150; dr <= 150; dr += 7) {
      for (int dc = -150; dc <= 150; dc += 7) {
        ASSERT_TRUE(store.exact(col + dc, row + dr)) << i;
        ASSERT_EQ(field.log_likelihood(col + dc, row + dr), reference.log_likelihood(col + dc, row + dr));
      }
    }
  }
  EXPECT_LE(published, store.totals().loads);  // wait_idle() commits too
  EXPECT_GT(store.totals().loads, 9U);
  EXPECT_GT(store.totals().evictions, 0U);
  EXPECT_EQ(store.totals().faults, 0U);
}

TEST(TileStoreThread, ACorruptTileIsCountedOnceAndNeverRetried) {
  test::TempDir dir;
  io::write_map(test::plantation(700, 560), dir.str(), "map");
  const std::string path = dir.file("map.agrimap");
  (void)compile_map(dir.file("map.yaml"), path, CompileOptions{});
  std::string b = test::read_bytes(path);
  const IndexEntry e = AgrimapFile(path).entry(0);
  b[static_cast<std::size_t>(e.offset) + 3] ^= 0x01;
  test::write_bytes(path, b);
  TileStore store(AgrimapFile(path), 4, LoadMode::kThread);
  const Point2 c[1] = {Pose2{-3.0, 2.0, 0.0} * Point2{6.4, 6.4}};  // middle of tile (0, 0)
  for (int i = 0; i < 5; ++i) {
    (void)store.request(c, 1.0);
    store.wait_idle();
  }
  EXPECT_EQ(store.totals().faults, 1U);
  EXPECT_FALSE(store.exact(128, 128));
  EXPECT_EQ(store.key(128, 128), store.saturated_key());
}

}  // namespace
}  // namespace agriloc::mapstore
