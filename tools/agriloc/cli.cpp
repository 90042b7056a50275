#include "cli.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace agriloc::cli {

Cli::Cli(std::string command, int argc, char** argv) : command_(std::move(command)) {
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
      continue;
    }
    // Split --key=value into two arguments.
    if (a.rfind("--", 0) == 0) {
      const auto eq = a.find('=');
      if (eq != std::string::npos) {
        args_.push_back(a.substr(0, eq));
        args_.push_back(a.substr(eq + 1));
        continue;
      }
    }
    args_.push_back(std::move(a));
  }
  used_.assign(args_.size(), false);
}

std::optional<std::string> Cli::take(const std::string& name, bool has_value) {
  std::optional<std::string> out;
  for (std::size_t i = 0; i < args_.size(); ++i) {
    if (used_[i] || args_[i] != name) continue;
    used_[i] = true;
    if (!has_value) return std::string{};
    if (i + 1 >= args_.size()) throw CliError(command_ + ": option " + name + " needs a value");
    used_[i + 1] = true;
    out = args_[i + 1];
  }
  return out;
}

bool Cli::flag(const std::string& name) { return take(name, false).has_value(); }

std::optional<std::string> Cli::optional(const std::string& name) { return take(name, true); }

std::string Cli::required(const std::string& name, const std::string& metavar) {
  auto v = take(name, true);
  if (!v) throw CliError(command_ + ": missing required option " + name + " " + metavar);
  return *v;
}

std::string Cli::string(const std::string& name, const std::string& fallback) {
  auto v = take(name, true);
  return v ? *v : fallback;
}

double parse_real(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) {
    throw CliError(what + ": '" + text + "' is not a finite number");
  }
  return v;
}

std::int64_t parse_integer(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE) {
    throw CliError(what + ": '" + text + "' is not an integer");
  }
  return v;
}

double Cli::real(const std::string& name, double fallback) {
  auto v = take(name, true);
  return v ? parse_real(*v, command_ + " " + name) : fallback;
}

std::int64_t Cli::integer(const std::string& name, std::int64_t fallback) {
  auto v = take(name, true);
  return v ? parse_integer(*v, command_ + " " + name) : fallback;
}

std::optional<std::vector<double>> Cli::real_list(const std::string& name, std::size_t n) {
  auto v = take(name, true);
  if (!v) return std::nullopt;
  std::vector<double> out;
  std::stringstream ss(*v);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(parse_real(item, command_ + " " + name));
  if (out.size() != n) {
    throw CliError(command_ + ": option " + name + " needs " + std::to_string(n) +
                   " comma-separated numbers, got '" + *v + "'");
  }
  return out;
}

std::vector<std::string> Cli::positionals() {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < args_.size(); ++i) {
    if (!used_[i] && args_[i].rfind("--", 0) != 0) {
      used_[i] = true;
      out.push_back(args_[i]);
    }
  }
  return out;
}

void Cli::finish() {
  for (std::size_t i = 0; i < args_.size(); ++i) {
    if (!used_[i]) throw CliError(command_ + ": unknown argument '" + args_[i] + "'");
  }
}

}  // namespace agriloc::cli
