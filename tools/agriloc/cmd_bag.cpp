// agriloc bag: inspect rosbag2 bags (MCAP or sqlite3) without ROS.
#include <cstdio>
#include <string>

#include "agriloc/bag/bag_reader.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr const char* kUsage = R"(usage: agriloc bag info PATH

Reads a rosbag2 bag completely (every record, chunk and CRC) and prints its
files, size, storage, duration, start and end, message count and, per topic,
the type, the message count and the serialization format, as `ros2 bag info`.

PATH  a bag folder (with metadata.yaml), or one .mcap or .db3 file

A file that cannot be read gives one error line (naming the file and the byte
offset or table) and exit status 1.
)";

}  // namespace

int cmd_bag(int argc, char** argv) {
  cli::Cli cli("agriloc bag", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const std::vector<std::string> args = cli.positionals();
  cli.finish();
  if (args.empty()) throw cli::CliError("agriloc bag: give a sub-command: info PATH");
  if (args[0] != "info") throw cli::CliError("agriloc bag: unknown sub-command '" + args[0] + "' (info)");
  if (args.size() != 2) throw cli::CliError("agriloc bag info: give exactly one PATH");
  const bag::BagSummary s = bag::summarize(args[1]);
  std::fputs(bag::format_summary(s).c_str(), stdout);
  return 0;
}

}  // namespace agriloc::tools
