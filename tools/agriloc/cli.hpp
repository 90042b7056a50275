#pragma once
// Minimal, strict command-line parsing for the agriloc sub-commands.
//
//   Cli cli("agriloc replay", argc, argv);          // argv[0] is the sub-command
//   auto map = cli.required("--map", "MAP.yaml");
//   auto seed = cli.integer("--seed", 1);
//   bool global = cli.flag("--global");
//   cli.finish();                                    // rejects anything unused
//
// Options take their value as the next argument or after '='. Errors throw
// CliError with a message naming the option; the dispatcher prints it with the
// command's usage and exits 2. Start-up code only: allocates freely.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace agriloc::cli {

class CliError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Cli {
 public:
  Cli(std::string command, int argc, char** argv);

  /// True if the boolean flag is present.
  bool flag(const std::string& name);
  /// The value of an option, if given.
  std::optional<std::string> optional(const std::string& name);
  /// The value of an option; CliError if missing.
  std::string required(const std::string& name, const std::string& metavar);
  std::string string(const std::string& name, const std::string& fallback);
  double real(const std::string& name, double fallback);
  std::int64_t integer(const std::string& name, std::int64_t fallback);
  /// A comma-separated list of exactly `n` reals (e.g. --initial-pose X,Y,YAW).
  std::optional<std::vector<double>> real_list(const std::string& name, std::size_t n);
  /// Remaining positional arguments (call before finish()).
  std::vector<std::string> positionals();
  /// Throws CliError naming the first argument no accessor consumed.
  void finish();
  /// True if --help or -h was given.
  [[nodiscard]] bool help() const noexcept { return help_; }
  [[nodiscard]] const std::string& command() const noexcept { return command_; }

 private:
  std::optional<std::string> take(const std::string& name, bool has_value);
  std::string command_;
  std::vector<std::string> args_;
  std::vector<bool> used_;
  bool help_{false};
};

/// Parse a real strictly (whole string, finite); CliError naming `what` otherwise.
double parse_real(const std::string& text, const std::string& what);
std::int64_t parse_integer(const std::string& text, const std::string& what);

}  // namespace agriloc::cli
