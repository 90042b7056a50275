#include "agriloc/io/map_loader.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_util.hpp"

namespace agriloc::io {
namespace {

using test::io_error_of;
using test::TempDir;

constexpr std::int64_t kCap = 1'000'000;

std::string pgm5(int w, int h, const std::vector<std::uint8_t>& px, int maxval = 255) {
  std::string s = "P5\n# test\n" + std::to_string(w) + " " + std::to_string(h) + "\n" + std::to_string(maxval) + "\n";
  s.append(px.begin(), px.end());
  return s;
}

MapMetadata meta(MapMode mode = MapMode::kTrinary, bool negate = false) {
  MapMetadata m;
  m.resolution_m = 0.5;
  m.origin = {1.0, 2.0, 0.0};
  m.mode = mode;
  m.negate = negate;
  m.occupied_thresh = 0.65;
  m.free_thresh = 0.196;
  return m;
}

TEST(Pgm, BinaryAndAsciiGiveTheSamePixels) {
  const GrayImage a = parse_pgm(pgm5(3, 2, {0, 1, 2, 3, 4, 255}), "a.pgm", kCap);
  const GrayImage b = parse_pgm("P2\n3 2\n# comment\n255\n0 1 2\n3 4 255\n", "b.pgm", kCap);
  EXPECT_EQ(a.width, 3);
  EXPECT_EQ(a.height, 2);
  EXPECT_EQ(a.pixels, b.pixels);
  EXPECT_EQ(a.pixels, (std::vector<std::uint8_t>{0, 1, 2, 3, 4, 255}));
}

TEST(Pgm, HeaderCommentsAnywhereInTheHeader) {
  const GrayImage a = parse_pgm("P5#a\n3 #b\n#c\n1\n255\nxyz", "a.pgm", kCap);
  EXPECT_EQ(a.width, 3);
  EXPECT_EQ(a.height, 1);
  EXPECT_EQ(a.pixels, (std::vector<std::uint8_t>{'x', 'y', 'z'}));
}

TEST(Pgm, SmallMaxvalIsRescaled) {
  const GrayImage a = parse_pgm("P2 2 1 15 0 15", "a.pgm", kCap);
  EXPECT_EQ(a.pixels, (std::vector<std::uint8_t>{0, 255}));
}

TEST(Pgm, CorruptImagesAreRejectedWithTheFileName) {
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P6\n1 1\n255\nabc", "x.pgm", kCap); }),
            "x.pgm: not a PGM image (expected P5 or P2 header)");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("\x89PNG\r\n\x1a\n....", "x.png", kCap); }),
            "x.png: PNG images are not supported; convert to PGM (e.g. 'convert map.png map.pgm')");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm(pgm5(4, 4, {1, 2, 3}), "x.pgm", kCap); }),
            "x.pgm: truncated raster: 3 of 16 bytes");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P5\n4 4\n", "x.pgm", kCap); }),
            "x.pgm: truncated header: missing maxval");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P5\n4 4\n65535\n", "x.pgm", kCap); }),
            "x.pgm: maxval 65535 not supported (8-bit PGM only: 1..255)");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P5\n0 4\n255\n", "x.pgm", kCap); }),
            "x.pgm: image has zero width or height");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P5\nab 4\n255\n", "x.pgm", kCap); }),
            "x.pgm: bad header: expected width");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P5\n99999999 4\n255\n", "x.pgm", kCap); }),
            "x.pgm: width out of range (at most 1048576)");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P5\n2000 1000\n255\n", "x.pgm", kCap); }),
            "x.pgm: image 2000 x 1000 = 2000000 cells exceeds map.max_cells 1000000");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P2\n2 2\n255\n1 2 3\n", "x.pgm", kCap); }),
            "x.pgm: truncated raster: 3 of 4 values");
  EXPECT_EQ(io_error_of([] { (void)parse_pgm("P2\n2 1\n200\n1 201\n", "x.pgm", kCap); }),
            "x.pgm: bad pixel value at index 1 (expected 0..200)");
}

TEST(MapGrid, Row0OfTheImageIsTheTopOfTheMap) {
  // Image (top row first): [black white] / [grey(205) white]
  const GrayImage img = parse_pgm(pgm5(2, 2, {0, 254, 205, 254}), "m.pgm", kCap);
  const OccupancyGrid g = image_to_grid(img, meta());
  ASSERT_EQ(g.width(), 2);
  ASSERT_EQ(g.height(), 2);
  EXPECT_EQ(g.at(0, 1), OccupancyGrid::kOccupied);  // top-left pixel -> last grid row
  EXPECT_EQ(g.at(1, 1), OccupancyGrid::kFree);
  EXPECT_EQ(g.at(0, 0), OccupancyGrid::kUnknown);   // 205: p = 0.19608 is not < 0.196
  EXPECT_EQ(g.at(1, 0), OccupancyGrid::kFree);
  // Cell-centre convention: cell (0, 0) centre is origin + (0.5, 0.5) * res.
  EXPECT_DOUBLE_EQ(g.cell_center(0, 0).x, 1.25);
  EXPECT_DOUBLE_EQ(g.cell_center(0, 0).y, 2.25);
  EXPECT_DOUBLE_EQ(g.resolution(), 0.5);
}

TEST(MapGrid, ThresholdsAreStrictLikeMapServer) {
  MapMetadata m = meta();
  m.occupied_thresh = 100.0 / 255.0;  // p of pixel 155 exactly: not > thresh -> unknown
  m.free_thresh = 50.0 / 255.0;       // p of pixel 205 exactly: not < thresh -> unknown
  const GrayImage img = parse_pgm(pgm5(4, 1, {154, 155, 205, 206}), "m.pgm", kCap);
  const OccupancyGrid g = image_to_grid(img, m);
  EXPECT_EQ(g.at(0, 0), OccupancyGrid::kOccupied);
  EXPECT_EQ(g.at(1, 0), OccupancyGrid::kUnknown);
  EXPECT_EQ(g.at(2, 0), OccupancyGrid::kUnknown);
  EXPECT_EQ(g.at(3, 0), OccupancyGrid::kFree);
}

TEST(MapGrid, NegateScaleAndRawModes) {
  const GrayImage img = parse_pgm(pgm5(4, 1, {0, 128, 255, 30}), "m.pgm", kCap);
  const OccupancyGrid neg = image_to_grid(img, meta(MapMode::kTrinary, true));
  EXPECT_EQ(neg.at(0, 0), OccupancyGrid::kFree);
  EXPECT_EQ(neg.at(1, 0), OccupancyGrid::kUnknown);
  EXPECT_EQ(neg.at(2, 0), OccupancyGrid::kOccupied);
  EXPECT_EQ(neg.at(3, 0), OccupancyGrid::kFree);

  const OccupancyGrid scale = image_to_grid(img, meta(MapMode::kScale));
  // pixel 128: p = 127/255 = 0.49804; ratio = (0.49804 - 0.196) / (0.65 - 0.196) = 0.66528
  EXPECT_EQ(scale.at(1, 0), static_cast<std::int8_t>(1.0 + 98.0 * ((127.0 / 255.0 - 0.196) / (0.65 - 0.196))));
  EXPECT_EQ(scale.at(1, 0), 66);
  EXPECT_EQ(scale.at(0, 0), OccupancyGrid::kOccupied);
  EXPECT_EQ(scale.at(2, 0), OccupancyGrid::kFree);

  const OccupancyGrid raw = image_to_grid(img, meta(MapMode::kRaw));
  EXPECT_EQ(raw.at(0, 0), 0);
  EXPECT_EQ(raw.at(1, 0), OccupancyGrid::kUnknown);  // > 100
  EXPECT_EQ(raw.at(3, 0), 30);
}

TEST(MapGrid, RotatedOriginPlacesCellCentres) {
  MapMetadata m = meta();
  m.origin = {1.0, 2.0, 1.5707963267948966};  // +90 deg: grid x runs along world +y
  const OccupancyGrid g = image_to_grid(parse_pgm(pgm5(2, 1, {0, 254}), "m.pgm", kCap), m);
  EXPECT_NEAR(g.cell_center(1, 0).x, 1.0 - 0.25, 1e-12);
  EXPECT_NEAR(g.cell_center(1, 0).y, 2.0 + 0.75, 1e-12);
  int col = -1;
  int row = -1;
  g.world_to_cell({0.8, 2.1}, col, row);
  EXPECT_EQ(col, 0);
  EXPECT_EQ(row, 0);
}

TEST(MapYaml, ParsesAllKeysAndResolvesTheImageNextToTheYaml) {
  const MapMetadata m = parse_map_yaml(
      "image: sub/m.pgm\nresolution: 0.1\norigin: [-1.5, 2, 0.25]\nnegate: 1\n"
      "occupied_thresh: 0.7\nfree_thresh: 0.2\nmode: scale\nextra_key: ignored\n",
      "/maps/site/map.yaml");
  EXPECT_EQ(m.image_path, "/maps/site/sub/m.pgm");
  EXPECT_DOUBLE_EQ(m.resolution_m, 0.1);
  EXPECT_DOUBLE_EQ(m.origin[0], -1.5);
  EXPECT_DOUBLE_EQ(m.origin[2], 0.25);
  EXPECT_TRUE(m.negate);
  EXPECT_DOUBLE_EQ(m.occupied_thresh, 0.7);
  EXPECT_DOUBLE_EQ(m.free_thresh, 0.2);
  EXPECT_EQ(m.mode, MapMode::kScale);
  EXPECT_EQ(parse_map_yaml("image: /abs/m.pgm\nresolution: 1\norigin: [0, 0, 0]\n", "rel/map.yaml").image_path,
            "/abs/m.pgm");
}

TEST(MapYaml, ErrorsNameFileLineAndKey) {
  const auto err = [](const std::string& text) {
    return io_error_of([&] { (void)parse_map_yaml(text, "map.yaml"); });
  };
  EXPECT_EQ(err("resolution: 0.05\norigin: [0, 0, 0]\n"), "map.yaml: missing required key 'image'");
  EXPECT_EQ(err("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n"),
            "map.yaml:2: key 'resolution': value -1 out of range (0, 1000] [m/cell]");
  EXPECT_EQ(err("image: m.pgm\nresolution: abc\norigin: [0, 0, 0]\n"),
            "map.yaml:2: key 'resolution': expected a finite number, got 'abc'");
  EXPECT_EQ(err("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n"),
            "map.yaml:3: key 'origin': expected a list [x, y, yaw] of 3 numbers");
  EXPECT_EQ(err("image: m.pgm\nresolution: 0.05\norigin: [0, .nan, 0]\n"),
            "map.yaml:3: key 'origin[1]': expected a finite number, got '.nan'");
  EXPECT_EQ(err("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\n"),
            "map.yaml:4: key 'negate': expected 0, 1, true or false");
  EXPECT_EQ(err("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fancy\n"),
            "map.yaml:4: key 'mode': expected trinary, scale or raw, got 'fancy'");
  EXPECT_EQ(err("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 1.5\n"),
            "map.yaml:4: key 'free_thresh': value 1.5 out of range [0, 1]");
  EXPECT_EQ(err("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.7\n"),
            "map.yaml:4: free_thresh must be below occupied_thresh");
  EXPECT_EQ(err("image: m.pgm\nresolution: [0.05\n"),
            "map.yaml:3: YAML syntax error: end of sequence flow not found");
  EXPECT_EQ(err("- a\n- b\n"), "map.yaml:1: map YAML must be a mapping");
  EXPECT_EQ(io_error_of([] { (void)load_map("/nonexistent/map.yaml", kCap); }),
            "/nonexistent/map.yaml: cannot open: No such file or directory");
  EXPECT_EQ(io_error_of([] { (void)load_map("/tmp", kCap); }), "/tmp: cannot open: is a directory");
}

TEST(MapYaml, MissingImageFileNamesTheImage) {
  TempDir dir;
  const std::string y = dir.write("map.yaml", "image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n");
  EXPECT_EQ(io_error_of([&] { (void)load_map(y, kCap); }),
            dir.file("missing.pgm") + ": cannot open: No such file or directory");
}

TEST(Pgm, OversizedFilesAreRefusedBeforeReading) {
  TempDir dir;
  const std::string p = dir.write("big.pgm", pgm5(300, 300, std::vector<std::uint8_t>(90000, 254)));
  EXPECT_EQ(read_pgm(p, 90000).pixels.size(), 90000u);
  // 8 bytes per allowed cell + 64 KiB of header slack: 100 cells allow 66336 bytes.
  EXPECT_EQ(io_error_of([&] { (void)read_pgm(p, 100); }),
            p + ": file of 90022 bytes is too large for map.max_cells 100");
}

TEST(WriteMap, RoundTripsATrinaryGrid) {
  TempDir dir;
  OccupancyGrid g(5, 3, 0.05, Pose2{-3.25, 4.5, 0.1});
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 5; ++c) g.set(c, r, OccupancyGrid::kFree);
  }
  g.set(0, 0, OccupancyGrid::kOccupied);
  g.set(4, 2, OccupancyGrid::kOccupied);
  g.set(2, 1, OccupancyGrid::kUnknown);
  write_map(g, dir.str(), "map");
  const std::string yaml = test::read_text(dir.file("map.yaml"));
  EXPECT_EQ(yaml,
            "image: map.pgm\nresolution: 0.05\norigin: [-3.25, 4.5, 0.1]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n");
  const GrayImage img = read_pgm(dir.file("map.pgm"), kCap);
  EXPECT_EQ(img.pixels[4], 0);             // top-right pixel = grid (4, 2)
  EXPECT_EQ(img.pixels[2 * 5 + 0], 0);     // bottom-left pixel = grid (0, 0)
  EXPECT_EQ(img.pixels[1 * 5 + 2], 205);
  EXPECT_EQ(img.pixels[0], 254);
  const LoadedMap back = load_map_with_metadata(dir.file("map.yaml"), kCap);
  EXPECT_EQ(back.grid.data(), g.data());
  EXPECT_DOUBLE_EQ(back.grid.origin().x, -3.25);
  EXPECT_DOUBLE_EQ(back.grid.origin().yaw, 0.1);
  EXPECT_DOUBLE_EQ(back.grid.resolution(), 0.05);
}

TEST(WriteMap, RejectsBadNamesAndFolders) {
  OccupancyGrid g(1, 1, 0.05, Pose2{});
  EXPECT_EQ(io_error_of([&] { write_map(g, "/tmp", "a b"); }),
            "write_map: basename 'a b' must be 1..200 characters of [A-Za-z0-9_.-]");
  EXPECT_EQ(io_error_of([&] { write_map(g, "/nonexistent", "map"); }),
            "/nonexistent/map.pgm: cannot create: No such file or directory");
}

TEST(LoadMap, TheMitCsailMapLoads) {
  const std::string path = AGRILOC_SHARED_DIR "/data/mit-csail/mit-csail_map.yaml";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  MapParams p;
  p.yaml = path;
  const OccupancyGrid g = load_map(p);
  EXPECT_EQ(g.width(), 1503);
  EXPECT_EQ(g.height(), 1794);
  EXPECT_DOUBLE_EQ(g.origin().x, -22.447);
  std::size_t occupied = 0;
  std::size_t free = 0;
  for (const auto v : g.data()) {
    occupied += v == OccupancyGrid::kOccupied ? 1u : 0u;
    free += v == OccupancyGrid::kFree ? 1u : 0u;
  }
  EXPECT_GT(occupied, 1000u);
  EXPECT_GT(free, 100000u);
  EXPECT_EQ(io_error_of([&] { (void)load_map(path, 1000); }),
            std::string(AGRILOC_SHARED_DIR "/data/mit-csail/mit-csail_map.pgm") +
                ": file of 2696445 bytes is too large for map.max_cells 1000");
  EXPECT_EQ(io_error_of([&] { (void)load_map(path, 2'000'000); }),
            std::string(AGRILOC_SHARED_DIR "/data/mit-csail/mit-csail_map.pgm") +
                ": image 1503 x 1794 = 2696382 cells exceeds map.max_cells 2000000");
}

}  // namespace
}  // namespace agriloc::io
