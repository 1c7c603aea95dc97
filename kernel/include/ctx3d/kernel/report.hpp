// ctx3d kernel — the run report: one self-contained HTML page for a run folder.
#pragma once

#include <string>

#include "ctx3d/data.hpp"

namespace ctx3d {

// Writes out_file (default RUN_DIR/report.html) and returns its path. Throws Error when
// run_dir is not a finished run folder.
CTX3D_API std::string write_report(const std::string& run_dir, const std::string& out_file = "");

}  // namespace ctx3d
