// agriloc map compile|info|verify|estate|bench: compiled, tiled maps (docs/maps.md).

#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "agriloc/amcl/likelihood_field.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/mapstore/agrimap_file.hpp"
#include "agriloc/mapstore/map_compiler.hpp"
#include "agriloc/mapstore/map_source.hpp"
#include "agriloc/mapstore/tile_store.hpp"
#include "agriloc/mapstore/tiled_field.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr const char* kUsage = R"(usage: agriloc map <action> [options]

  compile MAP.yaml OUT.agrimap [--distance-cap M] [--zstd-level N]
        stream a map_server map into a tiled, checksummed .agrimap
        (--distance-cap: distances exact up to M metres, default 2.55;
        must cover laser_likelihood_max_dist)
  info FILE.agrimap            print the header and tile counts
  verify FILE.agrimap [--source MAP.yaml]
        read and check every tile; with --source, also that FILE was compiled from MAP.yaml
  estate --paper MAP.yaml --blocks NXxNY --out DIR
        write DIR/estate.yaml + estate.pgm: the map tiled NX x NY times, streamed
  bench --map ESTATE(.yaml|.agrimap) --paper MAP.yaml [--particles N] [--beams N]
        [--scans N] [--speed M/S] [--range M] [--margin M] [--at X,Y] [--seed N]
        [--loader thread|inline]
        start-up, working-set memory and per-scan likelihood-field cost on
        the tiled estate against the dense paper field on the same run
)";

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

long vm_hwm_kib() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  return -1;
}

int do_compile(cli::Cli& c) {
  mapstore::CompileOptions o;
  o.distance_cap_m = c.real("--distance-cap", o.distance_cap_m);
  o.zstd_level = static_cast<int>(c.integer("--zstd-level", o.zstd_level));
  const auto pos = c.positionals();
  c.finish();
  if (pos.size() != 2) throw cli::CliError("agriloc map compile: expected MAP.yaml OUT.agrimap");
  const double t0 = now_s();
  const mapstore::CompileReport r = mapstore::compile_map(pos[0], pos[1], o);
  const double dt = now_s() - t0;
  const auto& h = r.header;
  std::printf("%s: %u x %u cells at %.3f m (%.1f x %.1f m), %u x %u tiles: %u stored, %u empty; %.1f MiB\n",
              pos[1].c_str(), h.width, h.height, h.resolution_m, h.width * h.resolution_m, h.height * h.resolution_m,
              h.tiles_x, h.tiles_y, h.stored_tiles, r.uniform_tiles, static_cast<double>(h.file_bytes) / 1048576.0);
  std::printf("compile %.2f s, peak RSS (VmHWM) %.1f MiB\n", dt, static_cast<double>(vm_hwm_kib()) / 1024.0);
  return 0;
}

int do_info(cli::Cli& c) {
  const auto pos = c.positionals();
  c.finish();
  if (pos.size() != 1) throw cli::CliError("agriloc map info: expected FILE.agrimap");
  const mapstore::AgrimapFile f(pos[0]);
  const auto& h = f.header();
  std::printf("format version %u, %u x %u cells at %.4f m, origin [%.3f, %.3f, %.4f]\n", h.version, h.width, h.height,
              h.resolution_m, h.origin_x_m, h.origin_y_m, h.origin_yaw_rad);
  std::printf("tiles %u x %u of %d cells: %u stored (largest %u bytes), %llu occupied cells\n", h.tiles_x, h.tiles_y,
              mapstore::kTileCells, h.stored_tiles, h.max_stored_bytes,
              static_cast<unsigned long long>(h.occupied_cells));
  std::printf("distance cap %.3f m (%u cells); source hash %016llx over %llu bytes; file %llu bytes\n",
              h.distance_cap_m, h.border_cells, static_cast<unsigned long long>(h.source_hash),
              static_cast<unsigned long long>(h.source_bytes), static_cast<unsigned long long>(h.file_bytes));
  return 0;
}

int do_verify(cli::Cli& c) {
  const auto source = c.optional("--source");
  const auto pos = c.positionals();
  c.finish();
  if (pos.size() != 1) throw cli::CliError("agriloc map verify: expected FILE.agrimap");
  const mapstore::AgrimapFile f(pos[0]);
  f.verify_tiles();
  if (source) {
    const mapstore::SourceId id = mapstore::hash_map_source(*source);
    f.check_source(id.hash, id.bytes, *source);
  }
  std::printf("%s: ok (%u tiles checked%s)\n", pos[0].c_str(), f.header().stored_tiles,
              source ? ", source matches" : "");
  return 0;
}

int do_estate(cli::Cli& c) {
  const std::string paper = c.required("--paper", "MAP.yaml");
  const std::string blocks = c.required("--blocks", "NXxNY");
  const std::string out = c.required("--out", "DIR");
  c.finish();
  const auto x = blocks.find('x');
  if (x == std::string::npos) throw cli::CliError("agriloc map estate: --blocks expects NXxNY, e.g. 8x10");
  const auto nx = cli::parse_integer(blocks.substr(0, x), "--blocks");
  const auto ny = cli::parse_integer(blocks.substr(x + 1), "--blocks");
  if (nx < 1 || ny < 1 || nx > 1000 || ny > 1000) throw cli::CliError("agriloc map estate: --blocks out of range 1..1000");
  const io::MapMetadata meta = io::read_map_yaml(paper);
  const io::GrayImage img = io::read_pgm(meta.image_path, 100'000'000);
  std::filesystem::create_directories(out);
  const std::string pgm = (std::filesystem::path(out) / "estate.pgm").string();
  std::FILE* f = std::fopen(pgm.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error(pgm + ": cannot create");
  const auto w = static_cast<std::size_t>(img.width);
  const std::size_t ow = w * static_cast<std::size_t>(nx);
  const std::size_t oh = static_cast<std::size_t>(img.height) * static_cast<std::size_t>(ny);
  std::fprintf(f, "P5\n%zu %zu\n255\n", ow, oh);
  std::vector<std::uint8_t> row(ow);
  bool ok = true;
  for (std::size_t r = 0; r < oh; ++r) {
    const std::uint8_t* src = img.pixels.data() + (r % static_cast<std::size_t>(img.height)) * w;
    for (std::int64_t b = 0; b < nx; ++b) std::memcpy(row.data() + static_cast<std::size_t>(b) * w, src, w);
    ok = ok && std::fwrite(row.data(), 1, ow, f) == ow;
  }
  ok = std::fclose(f) == 0 && ok;
  if (!ok) throw std::runtime_error(pgm + ": write failed");
  const std::string yaml = (std::filesystem::path(out) / "estate.yaml").string();
  std::ofstream y(yaml);
  y << "image: estate.pgm\nresolution: " << meta.resolution_m << "\norigin: [" << meta.origin[0] << ", "
    << meta.origin[1] << ", 0.0]\nnegate: " << (meta.negate ? 1 : 0) << "\noccupied_thresh: " << meta.occupied_thresh
    << "\nfree_thresh: " << meta.free_thresh << "\nmode: trinary\n";
  if (!y) throw std::runtime_error(yaml + ": write failed");
  std::printf("%s: %zu x %zu cells (%.1f x %.1f m, %.1f MB image)\n", yaml.c_str(), ow, oh,
              static_cast<double>(ow) * meta.resolution_m, static_cast<double>(oh) * meta.resolution_m,
              static_cast<double>(ow * oh) / 1e6);
  return 0;
}

struct Beam {
  double x;
  double y;
};

int do_bench(cli::Cli& c) {
  const std::string map = c.required("--map", "ESTATE");
  const std::string paper = c.required("--paper", "MAP.yaml");
  const auto particles = static_cast<std::size_t>(c.integer("--particles", 5000));
  const auto beams = static_cast<std::size_t>(c.integer("--beams", 100));
  const auto scans = static_cast<std::size_t>(c.integer("--scans", 400));
  const double range = c.real("--range", 30.0);
  const double margin = c.real("--margin", 12.8);
  const auto at = c.real_list("--at", 2);
  const auto seed = static_cast<std::uint32_t>(c.integer("--seed", 1));
  const double speed = c.real("--speed", 1.0);
  const std::string loader = c.string("--loader", "thread");
  c.finish();
  if (loader != "thread" && loader != "inline") throw cli::CliError("agriloc map bench: --loader thread|inline");
  const mapstore::LoadMode mode = loader == "thread" ? mapstore::LoadMode::kThread : mapstore::LoadMode::kInline;
  if (particles == 0 || beams == 0 || scans == 0) throw cli::CliError("agriloc map bench: counts must be > 0");

  // Tiled start-up: resolve (compile when the cache is stale), open, pool, first prefetch.
  const double t_resolve = now_s();
  const mapstore::ResolvedMap resolved = mapstore::resolve_compiled_map(map, mapstore::CompileOptions{});
  const double t0 = now_s();
  mapstore::AgrimapFile file(resolved.agrimap);
  const double res = file.header().resolution_m;
  mapstore::TileStore store(std::move(file), mapstore::TileStore::slots_for(range + margin, res, 1), mode);
  // The between-scan step on the estimator thread, and the same with the tiles settled (not timed).
  const auto step = [&](Point2 centre) {
    const Point2 c1[1] = {centre};
    if (mode == mapstore::LoadMode::kInline) {
      (void)store.prefetch(c1, range + margin);
    } else {
      (void)store.request(c1, range + margin);
      (void)store.commit();
    }
  };
  const auto settle = [&](Point2 centre) {
    step(centre);
    if (mode == mapstore::LoadMode::kThread) store.wait_idle();
  };
  const amcl::LikelihoodFieldParams lfp{};
  const mapstore::TiledLikelihoodField tiled(store, lfp);
  const io::MapMetadata pmeta = io::read_map_yaml(paper);
  const Pose2 origin = store.origin();
  // Default start: the middle of the estate's middle paper block, 5 m before its centre.
  const io::PgmRowReader paper_image(pmeta.image_path);
  const double block_x = paper_image.width() * res;
  const double block_y = paper_image.height() * res;
  const double mid_x = (std::floor(store.width() * res / block_x / 2.0) + 0.5) * block_x - 5.0;
  const double mid_y = (std::floor(store.height() * res / block_y / 2.0) + 0.5) * block_y;
  const Point2 start = at ? Point2{(*at)[0], (*at)[1]} : origin * Point2{mid_x, mid_y};
  const Point2 first[1] = {start};
  settle(first[0]);
  const double startup_s = now_s() - t0;
  const std::uint64_t first_loads = store.totals().loads;

  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Beam> beam(beams);
  for (auto& b : beam) {
    const double a = -2.35 + 4.7 * u01(rng);
    const double r = 1.0 + (range - 1.0) * u01(rng);
    b = {r * std::cos(a), r * std::sin(a)};
  }
  std::vector<Pose2> offsets(particles);
  for (auto& p : offsets) p = Pose2{0.2 * n01(rng), 0.2 * n01(rng), 0.05 * n01(rng)};

  const double inv_res = 1.0 / store.resolution();
  const auto gather = [&](const Pose2& pose, const Pose2& grid_T_world, auto&& ll) {
    double sum = 0.0;
    for (const Pose2& o : offsets) {
      const Pose2 p = grid_T_world * (pose * o);
      const double cs = std::cos(p.yaw);
      const double sn = std::sin(p.yaw);
      for (const Beam& b : beam) {
        const double gx = (p.x + cs * b.x - sn * b.y) * inv_res;
        const double gy = (p.y + sn * b.x + cs * b.y) * inv_res;
        sum += ll(static_cast<int>(std::floor(gx)), static_cast<int>(std::floor(gy)));
      }
    }
    return sum;
  };
  // The run: --speed m/s along +x at 40 Hz, heading 0.
  const double step_m = speed / 40.0;
  const Pose2 grid_T_world = origin.inverse();
  // Phase 1, the tiled run alone (its memory and between-scan prefetch).
  std::vector<double> tiled_sum(scans);
  double prefetch_ms_sum = 0.0;
  double prefetch_ms_max = 0.0;
  double step_cpu_ms_sum = 0.0;
  double step_cpu_ms_max = 0.0;
  const auto pose_at = [&](std::size_t i) { return Pose2{start.x + step_m * static_cast<double>(i), start.y, 0.0}; };
  for (std::size_t i = 0; i < scans; ++i) {
    const Pose2 pose = pose_at(i);
    tiled_sum[i] = gather(pose, grid_T_world, [&](int col, int row) { return tiled.log_likelihood(col, row); });
    const double b = now_s();
    const double b_cpu = thread_cpu_s();
    step(Point2{pose.x, pose.y});
    const double pf = (now_s() - b) * 1e3;
    const double pf_cpu = (thread_cpu_s() - b_cpu) * 1e3;
    step_cpu_ms_sum += pf_cpu;
    step_cpu_ms_max = std::max(step_cpu_ms_max, pf_cpu);
    prefetch_ms_sum += pf;
    prefetch_ms_max = std::max(prefetch_ms_max, pf);
  }
  const long hwm_tiled = vm_hwm_kib();

  // Phase 2, the same run on the dense paper field (the estate repeats it with
  // its period), interleaved scan by scan with the tiled one so both see the
  // same machine load (the tiles settled at each pose, untimed).
  const OccupancyGrid pgrid = io::load_map(paper, 100'000'000);
  const amcl::LikelihoodField dense(pgrid, lfp);
  const Point2 local = grid_T_world * start;
  const Pose2 paper_T_world = Pose2{pmeta.origin[0], pmeta.origin[1], pmeta.origin[2]}.inverse();
  const Point2 shift{std::floor(local.x / block_x) * block_x, std::floor(local.y / block_y) * block_y};
  double dense_ns = 0.0;
  double tiled_ns = 0.0;
  std::size_t same = 0;
  for (std::size_t i = 0; i < scans; ++i) {
    const Pose2 pose = pose_at(i);
    const Pose2 ppose{pose.x - shift.x, pose.y - shift.y, pose.yaw};
    settle(Point2{pose.x, pose.y});
    double s_dense = 0.0;
    double s_tiled = 0.0;
    for (int k = 0; k < 2; ++k) {
      const bool dense_now = (i + static_cast<std::size_t>(k)) % 2 == 0;
      const double a = thread_cpu_s();  // CPU time: robust to other load on the machine
      if (dense_now) {
        s_dense = gather(ppose, paper_T_world, [&](int col, int row) { return dense.log_likelihood(col, row); });
        dense_ns += (thread_cpu_s() - a) * 1e9;
      } else {
        s_tiled = gather(pose, grid_T_world, [&](int col, int row) { return tiled.log_likelihood(col, row); });
        tiled_ns += (thread_cpu_s() - a) * 1e9;
      }
    }
    same += s_dense == tiled_sum[i] && s_tiled == tiled_sum[i] ? 1U : 0U;
  }
  const double n = static_cast<double>(scans);
  std::printf("map %s%s\n", resolved.agrimap.c_str(), resolved.compiled ? " (compiled now)" : "");
  if (resolved.compiled) {
    std::printf("compile (into the cache) %.2f s\n", t0 - t_resolve);
  } else if (resolved.from_cache) {
    std::printf("cache check (source hash) %.2f s\n", t0 - t_resolve);
  }
  std::printf("start-up %.3f s (open, %zu-slot pool %.1f MiB, first window %llu tiles, loader %s)\n", startup_s,
              store.slots(), static_cast<double>(store.memory_bytes()) / 1048576.0,
              static_cast<unsigned long long>(first_loads), loader.c_str());
  std::printf("per scan, thread CPU (%zu particles x %zu beams): tiled %.1f us, dense paper field %.1f us, ratio %.3f\n",
              particles, beams, tiled_ns / n / 1e3, dense_ns / n / 1e3, tiled_ns / dense_ns);
  std::printf("between-scan step on the estimator thread: wall mean %.3f ms, max %.3f ms; thread CPU mean %.3f ms, "
              "max %.3f ms; %llu loads, %llu overflow, %llu faults\n",
              prefetch_ms_sum / n, prefetch_ms_max, step_cpu_ms_sum / n, step_cpu_ms_max, static_cast<unsigned long long>(store.totals().loads),
              static_cast<unsigned long long>(store.totals().overflow),
              static_cast<unsigned long long>(store.totals().faults));
  std::printf("identical scan scores (tiled, live run = dense): %zu of %zu; peak RSS (VmHWM) after the tiled run %.1f MiB\n", same, scans,
              static_cast<double>(hwm_tiled) / 1024.0);
  return 0;
}

}  // namespace

int cmd_map(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string action = argv[1];
  cli::Cli c("agriloc map " + action, argc - 1, argv + 1);
  if (c.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (action == "compile") return do_compile(c);
  if (action == "info") return do_info(c);
  if (action == "verify") return do_verify(c);
  if (action == "estate") return do_estate(c);
  if (action == "bench") return do_bench(c);
  throw cli::CliError("agriloc map: unknown action '" + action + "' (compile, info, verify, estate, bench)");
}

}  // namespace agriloc::tools
