// agriloc_core is header-mostly; this translation unit checks the headers compile alone.
#include "agriloc/core/laser_params.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/params.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/core/time.hpp"
#include "agriloc/core/types.hpp"
