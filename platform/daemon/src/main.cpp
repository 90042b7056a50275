// agrilocd: the localisation daemon (see agriloc/daemon/daemon.hpp).
#include "agriloc/daemon/daemon.hpp"

int main(int argc, char** argv) { return agriloc::daemon::agrilocd_main(argc, argv); }
