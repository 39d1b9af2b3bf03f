// `copterhealth ulog info|dump`: look inside a PX4 ULog file (docs/ulog.md).
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <string>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/io/text_file.hpp"
#include "copterhealth/io/ulog.hpp"

namespace copterhealth::cli {
namespace {

struct UlogOptions {
  std::string input;
  std::string topic;
  unsigned instance = 0;
  std::string out;
};

std::string seconds(std::uint64_t microseconds) {
  char text[48];
  std::snprintf(text, sizeof text, "%.3f s", double(microseconds) * 1e-6);
  return text;
}

/// Text made safe for a terminal: control bytes as \xNN.
std::string printable(const std::string& text) {
  std::string safe;
  for (const char c : text) {
    const auto b = static_cast<unsigned char>(c);
    if (b < 0x20 || b == 0x7f) {
      char escape[8];
      std::snprintf(escape, sizeof escape, "\\x%02x", b);
      safe += escape;
    } else {
      safe += c;
    }
  }
  return safe;
}

/// A log with no data at all is refused: nothing in it can be evaluated, and random bytes behind
/// a valid header read that way.
io::ULog read_log_with_data(const std::string& path) {
  io::ULog log = io::ULog::read(path);
  if (log.total_samples() == 0) {
    const std::size_t at = log.warnings().empty() ? log.file_size() : log.warnings().front().offset;
    std::string why = log.warnings().empty() ? "the log ends before any data message"
                                             : log.warnings().front().message;
    throw InputError(path, 0, "", "byte " + std::to_string(at) + ": no data could be read from this ULog (" + why + ")");
  }
  return log;
}

int run_info(const UlogOptions& options) {
  const io::ULog log = read_log_with_data(options.input);
  std::ostream& out = std::cout;
  out << "file: " << options.input << " (" << log.file_size() << " bytes)\n";
  out << "ULog format version: " << unsigned(log.version()) << "\n";
  out << "logging start: " << seconds(log.start_timestamp_us()) << " (header timestamp, since boot)\n";
  const std::uint64_t last = log.last_timestamp_us();
  out << "duration: " << (last >= log.start_timestamp_us() ? seconds(last - log.start_timestamp_us()) : "0.000 s")
      << " (to the last data timestamp, " << seconds(last) << ")\n";
  if (const auto& flags = log.flag_bits()) {
    char bits[64];
    std::snprintf(bits, sizeof bits, "compat[0]=0x%02x incompat[0]=0x%02x", flags->compat[0], flags->incompat[0]);
    out << "flag bits: " << bits;
    std::string appended;
    for (const auto offset : flags->appended_offsets)
      if (offset != 0) appended += (appended.empty() ? "" : ", ") + std::to_string(offset);
    if (!appended.empty()) out << ", appended data at bytes " << appended;
    out << "\n";
  } else {
    out << "flag bits: none (file written before format version 2)\n";
  }

  out << "info (" << log.info().size() << " keys):\n";
  for (const auto& [key, value] : log.info()) {
    std::string text = printable(value.text());
    if (text.size() > 100) text = text.substr(0, 100) + "...";
    out << "  " << key << ": " << text << "\n";
  }
  if (!log.multi_info().empty()) {
    out << "multi-info (" << log.multi_info().size() << " keys):\n";
    for (const auto& [key, lists] : log.multi_info()) {
      std::size_t parts = 0;
      for (const auto& list : lists) parts += list.size();
      out << "  " << key << ": " << lists.size() << (lists.size() == 1 ? " value" : " values") << " in " << parts
          << (parts == 1 ? " message\n" : " messages\n");
    }
  }
  out << "parameters: " << log.parameters().size() << " (" << log.changed_parameters().size()
      << " changes in flight, " << log.default_parameters().size() << " default values)\n";

  std::map<std::string, std::size_t> levels;
  for (const auto& message : log.logged_messages()) ++levels[std::string(io::ulog_level_name(message.level))];
  out << "logged messages: " << log.logged_messages().size();
  if (!levels.empty()) {
    out << " (";
    bool first = true;
    for (const auto& [level, count] : levels) {
      out << (first ? "" : ", ") << level << " " << count;
      first = false;
    }
    out << ")";
  }
  out << "\n";
  std::size_t dropped = 0, longest = 0;
  for (const auto& dropout : log.dropouts()) {
    dropped += dropout.duration_ms;
    longest = std::max<std::size_t>(longest, dropout.duration_ms);
  }
  out << "dropouts: " << log.dropouts().size();
  if (!log.dropouts().empty()) out << " (total " << dropped << " ms, longest " << longest << " ms)";
  out << "\n";

  std::vector<const io::ULogSubscription*> topics;
  for (const auto& subscription : log.subscriptions()) topics.push_back(&subscription);
  std::stable_sort(topics.begin(), topics.end(), [](const auto* a, const auto* b) {
    return a->topic != b->topic ? a->topic < b->topic : a->instance < b->instance;
  });
  std::size_t width = 5;
  for (const auto* t : topics) width = std::max(width, t->topic.size());
  out << "topics (" << topics.size() << " subscriptions, " << log.total_samples() << " samples):\n";
  char row[512];
  std::snprintf(row, sizeof row, "  %-*s %8s %6s %8s %12s %12s\n", int(width), "topic", "instance", "msg_id",
                "samples", "first_s", "last_s");
  out << row;
  for (const auto* t : topics) {
    const auto* stamps = log.timestamps(t->topic, t->instance);
    const bool own = log.subscription(t->topic, t->instance) == t;  // stamps belong to the latest one
    std::string first = "-", last_stamp = "-";
    if (own && stamps != nullptr && !stamps->empty()) {
      char value[32];
      std::snprintf(value, sizeof value, "%.3f", double(stamps->front()) * 1e-6);
      first = value;
      std::snprintf(value, sizeof value, "%.3f", double(stamps->back()) * 1e-6);
      last_stamp = value;
    }
    std::snprintf(row, sizeof row, "  %-*s %8u %6u %8zu %12s %12s%s\n", int(width), printable(t->topic).c_str(),
                  unsigned(t->instance), unsigned(t->msg_id), t->samples, first.c_str(), last_stamp.c_str(),
                  t->problem.empty() ? "" : "  (not decodable)");
    out << row;
  }
  out << "warnings: " << log.warning_count() << "\n";
  for (std::size_t i = 0; i < log.warnings().size() && i < 20; ++i)
    out << "  byte " << log.warnings()[i].offset << ": " << printable(log.warnings()[i].message) << "\n";
  if (log.warning_count() > 20) out << "  ...\n";
  return kExitOk;
}

int run_dump(const UlogOptions& options) {
  const io::ULog log = read_log_with_data(options.input);
  const io::ULogSubscription* subscription = log.subscription(options.topic, options.instance);
  if (subscription == nullptr) {
    std::string available;
    for (const auto& s : log.subscriptions())
      if (s.samples > 0 && available.find(" " + s.topic + ",") == std::string::npos) available += " " + s.topic + ",";
    if (!available.empty()) available.pop_back();
    throw InputError(options.input, 0, "--topic",
                     "no topic '" + options.topic + "' with instance " + std::to_string(options.instance) +
                         " in this log (topics with data:" + available + ")");
  }
  if (!subscription->problem.empty())
    throw InputError(options.input, 0, "--topic",
                     "byte " + std::to_string(subscription->offset) + ": topic '" + options.topic +
                         "' cannot be decoded: " + subscription->problem);
  if (subscription->samples == 0)
    throw InputError(options.input, 0, "--topic",
                     "topic '" + options.topic + "' instance " + std::to_string(options.instance) +
                         " is subscribed but has no samples");
  io::AtomicOutputFile out(options.out);
  io::write_ulog_csv(log, *subscription, out.stream());
  out.commit();
  return kExitOk;
}

}  // namespace

void add_ulog_command(CLI::App& app, Action& action) {
  CLI::App* ulog = app.add_subcommand("ulog", "Inspect a PX4 ULog flight log");
  ulog->require_subcommand(1);

  auto info_options = std::make_shared<UlogOptions>();
  CLI::App* info = ulog->add_subcommand("info", "Summary: version, duration, topics, info, messages, dropouts");
  info->add_option("input", info_options->input, "ULog file (.ulg)")->required();
  info->callback([&action, info_options] { action = [info_options] { return run_info(*info_options); }; });

  auto dump_options = std::make_shared<UlogOptions>();
  CLI::App* dump = ulog->add_subcommand("dump", "Write one topic's flattened fields as CSV (timestamp in µs first)");
  dump->add_option("input", dump_options->input, "ULog file (.ulg)")->required();
  dump->add_option("--topic", dump_options->topic, "Topic (format) name, e.g. sensor_combined")->required();
  dump->add_option("--instance", dump_options->instance, "multi_id of the topic")->capture_default_str();
  dump->add_option("--out", dump_options->out, "Output CSV file")->required();
  dump->callback([&action, dump_options] { action = [dump_options] { return run_dump(*dump_options); }; });
}

}  // namespace copterhealth::cli
