// Placeholder until its issue lands: reports that the command is not built yet.
#include <cstdio>

#include "commands.hpp"

namespace agriloc::tools {

int cmd_config(int /*argc*/, char** argv) {
  std::fprintf(stderr, "agriloc %s: not implemented yet\n", argv[0]);
  return 1;
}

}  // namespace agriloc::tools
