// Fuzz target: the .agrimap reader (open + every tile) on arbitrary bytes.
// Any outcome but a clean open or an io::IoError is a failure.

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "agriloc/io/io_error.hpp"
#include "agriloc/mapstore/agrimap_file.hpp"
#include "agriloc/mapstore/tile_store.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // An in-memory file, opened by path as the daemon does.
  static const int fd = ::memfd_create("agrimap_fuzz", MFD_CLOEXEC);
  if (fd < 0 || ::ftruncate(fd, 0) != 0 || ::pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) return 0;
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  try {
    agriloc::mapstore::TileStore store(agriloc::mapstore::AgrimapFile(path), 4);
    const agriloc::Point2 c[1] = {store.origin() * agriloc::Point2{1.0, 1.0}};
    (void)store.prefetch(c, 20.0);
    (void)store.key(3, 3);
    store.file().verify_tiles();
  } catch (const agriloc::io::IoError&) {
  }
  return 0;
}
