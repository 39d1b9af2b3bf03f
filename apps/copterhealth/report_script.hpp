// Finding a Python with matplotlib and the figure/report script, for `run` and `evaluate`.
#pragma once

#include <optional>
#include <string>

namespace copterhealth::cli {

/// Runs python/report/<script> (make_report.py for `run`, log_report.py for a ULog `evaluate`)
/// on `out_dir` with a Python that has matplotlib. Returns false (after saying why and how to
/// get the figures on stderr) when it cannot.
bool make_figures_and_report(const std::string& out_dir, const std::string& script = "make_report.py");

}  // namespace copterhealth::cli
