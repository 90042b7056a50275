// agrilocd's command line: start-up errors exit 1 with one clear message, usage errors exit 2.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "agriloc/daemon/daemon.hpp"

namespace agriloc::daemon {

namespace {
void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: agrilocd --config FILE [--check] [--quiet] [--bench]\n"
               "  --config FILE  agriloc YAML configuration (default /etc/agriloc/agriloc.yaml)\n"
               "  --check        validate the configuration (every problem), then map and devices; exit\n"
               "  --quiet        log warnings and errors only\n"
               "  --bench        print latency / memory / allocation figures at exit\n");
}
}  // namespace

int agrilocd_main(int argc, char** argv) {
  std::string config_path = config::kDefaultConfigPath;
  bool check = false;
  bool bench = false;
  DaemonHooks hooks;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "--config") == 0 && i + 1 < argc) config_path = argv[++i];
    else if (std::strncmp(a, "--config=", 9) == 0) config_path = a + 9;
    else if (std::strcmp(a, "--check") == 0) check = true;
    else if (std::strcmp(a, "--quiet") == 0) hooks.quiet = true;
    else if (std::strcmp(a, "--bench") == 0) bench = true;
    else if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0) {
      usage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "<3>agrilocd: unknown or incomplete option '%s'\n", a);
      usage(stderr);
      return 2;
    }
  }
  DaemonReport report;
  try {
    // Every problem of the file, before the map or any device is opened.
    config::Config cfg;
    try {
      cfg = config::load_config(config_path);
      for (const auto& n : cfg.notes) std::fprintf(stderr, "<5>agrilocd: %s\n", n.c_str());
    } catch (const config::ConfigError& e) {
      for (const auto& p : e.problems()) std::fprintf(stderr, "<3>agrilocd: %s\n", p.c_str());
      std::fprintf(stderr, "<3>agrilocd: start-up failed: %zu configuration problem%s\n", e.problems().size(),
                   e.problems().size() == 1 ? "" : "s");
      return 1;
    }
    Daemon d(cfg, hooks);
    if (check) {
      std::fprintf(stderr, "<5>agrilocd: %s: configuration, map and sources OK\n", config_path.c_str());
      return 0;
    }
    report = d.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "<3>agrilocd: start-up failed: %s\n", e.what());
    return 1;
  }
  if (bench) std::fprintf(stdout, "%s", format_report(report).c_str());
  return report.exit_code;
}

}  // namespace agriloc::daemon
