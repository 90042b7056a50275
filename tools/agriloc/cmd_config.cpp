// agriloc config: validate a configuration file or print the defaults.
//
//   agriloc config --check FILE [--print]   OK, or every problem of FILE (exit 1)
//   agriloc config --print-defaults         the full default file (config/agriloc.yaml)
//   agriloc config --keys                   every parameter as section.key

#include <cstdio>

#include "agriloc/config/config.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {

namespace {
constexpr const char* kUsage =
    "usage: agriloc config --check FILE [--print]\n"
    "       agriloc config --print-defaults\n"
    "       agriloc config --keys\n"
    "  --check FILE      validate FILE (no map or device needed): 'FILE: OK', or every\n"
    "                    problem, one a line with line, key and allowed range (exit 1)\n"
    "  --print           with --check: print the effective configuration (defaults filled in)\n"
    "  --print-defaults  print every parameter with its default, help, unit and range\n"
    "  --keys            list every parameter as section.key\n";
}  // namespace

int cmd_config(int argc, char** argv) {
  cli::Cli cli("agriloc config", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const auto check = cli.optional("--check");
  const bool print = cli.flag("--print");
  const bool defaults = cli.flag("--print-defaults");
  const bool keys = cli.flag("--keys");
  cli.finish();
  const int modes = (check ? 1 : 0) + (defaults ? 1 : 0) + (keys ? 1 : 0);
  if (modes != 1) throw cli::CliError("agriloc config: give exactly one of --check FILE, --print-defaults, --keys");
  if (print && !check) throw cli::CliError("agriloc config: --print needs --check FILE");

  if (defaults) {
    std::fputs(config::dump_config(config::Config{}).c_str(), stdout);
    return 0;
  }
  if (keys) {
    for (const auto& k : config::config_keys()) std::printf("%s\n", k.c_str());
    return 0;
  }
  try {
    const config::Config c = config::load_config(*check);
    for (const auto& n : c.notes) std::fprintf(stderr, "note: %s\n", n.c_str());
    if (print) {
      std::fputs(config::dump_config(c).c_str(), stdout);
    } else {
      std::printf("%s: OK\n", check->c_str());
    }
    return 0;
  } catch (const config::ConfigError& e) {
    for (const auto& p : e.problems()) std::fprintf(stderr, "%s\n", p.c_str());
    if (e.problems().size() > 1) std::fprintf(stderr, "%s: %zu problems\n", check->c_str(), e.problems().size());
    return 1;
  }
}

}  // namespace agriloc::tools
