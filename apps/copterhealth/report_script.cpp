#include "report_script.hpp"

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sys/wait.h>
#include <vector>

#include "copterhealth/core/interrupt.hpp"

namespace copterhealth::cli {
namespace {

std::string quoted(const std::string& text) {
  std::string result = "'";
  for (char c : text) result += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return result + "'";
}

/// The report script: $COPTERHEALTH_REPORT_SCRIPT (make_report.py only), else the installed one
/// beside the binary (../share/copterhealth: make_report.py and log_report.py are installed),
/// else the copy in the source tree this binary was built from.
std::optional<std::string> report_script(const std::string& name) {
  std::vector<std::filesystem::path> candidates;
  if (const char* env = std::getenv("COPTERHEALTH_REPORT_SCRIPT"); env != nullptr && name == "make_report.py")
    candidates.emplace_back(env);
  std::error_code error;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) candidates.push_back(self.parent_path().parent_path() / "share/copterhealth" / name);
  candidates.emplace_back(std::filesystem::path(COPTERHEALTH_SOURCE_DIR) / "python/report" / name);
  for (const auto& candidate : candidates)
    if (std::filesystem::is_regular_file(candidate, error)) return candidate.string();
  return std::nullopt;
}

/// A Python 3 that can import matplotlib: $COPTERHEALTH_PYTHON, python3 on PATH, or Debian's.
std::optional<std::string> python_with_matplotlib() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("COPTERHEALTH_PYTHON")) candidates.emplace_back(env);
  candidates.emplace_back("python3");
  candidates.emplace_back("/usr/bin/python3");
  for (const auto& python : candidates) {
    const std::string probe = quoted(python) + " -c 'import matplotlib, numpy' >/dev/null 2>&1";
    if (std::system(probe.c_str()) == 0) return python;
  }
  return std::nullopt;
}

}  // namespace

bool make_figures_and_report(const std::string& out_dir, const std::string& script_name) {
  const auto script = report_script(script_name);
  const auto python = python_with_matplotlib();
  if (!script || !python) {
    std::fprintf(stderr,
                 "copterhealth: figures and report.html skipped: %s. The CSV and JSON outputs are complete.\n"
                 "  To get them: apt-get install python3-matplotlib python3-numpy, then\n"
                 "  python3 python/report/%s %s\n",
                 !script ? "the report script was not found"
                         : "no Python 3 with matplotlib and NumPy (set COPTERHEALTH_PYTHON to choose one)",
                 script_name.c_str(), out_dir.c_str());
    return false;
  }
  const std::string command = quoted(*python) + " " + quoted(*script) + " " + quoted(out_dir);
  // The script's exit codes: 0 all drawn; 1 report written but some figure not drawn (its notes
  // say which); 2 bad outputs; 3 no NumPy/matplotlib.
  const int status = std::system(command.c_str());  // ignores SIGINT meanwhile, as POSIX says
  // The script stopped by Ctrl-C (the terminal signals the whole process group), or this process
  // asked to stop while it ran: the run stops as interrupted.
  if (WIFSIGNALED(status) && (WTERMSIG(status) == SIGINT || WTERMSIG(status) == SIGTERM))
    note_interrupt(WTERMSIG(status));
  throw_if_interrupted();
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 1) {
    std::fprintf(stderr, "copterhealth: warning: report.html written, but some figures were not drawn (see the notes above)\n");
    return true;
  }
  if (code != 0) {
    std::fprintf(stderr, "copterhealth: the report script failed (exit %d): %s\n", code, command.c_str());
    return false;
  }
  return true;
}

}  // namespace copterhealth::cli
