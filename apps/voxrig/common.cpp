#include "common.hpp"

#include <atomic>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::cli {

namespace {
std::atomic<bool> g_hard_stop{true};
}  // namespace

bool hard_stop_enabled() { return g_hard_stop; }
void disable_hard_stop() { g_hard_stop = false; }

void add_raw_options(CLI::App* app, InputOptions& in) {
  app->add_option("--dims", in.dims, "raw input (any extension): NX,NY,NZ")->delimiter(',')->expected(3);
  app->add_option("--type", in.type, "raw input: uint8|int8|uint16|int16|uint32|int32|float32|float64");
  app->add_option("--spacing", in.spacing,
                  "SX,SY,SZ in mm: raw input (default 1,1,1) and TIFF stacks; overrides other files' spacing")
      ->delimiter(',')
      ->expected(3);
  app->add_flag("--big-endian", in.big_endian, "raw input: samples are big-endian");
  app->add_option("--header-bytes", in.header_bytes, "raw input: bytes to skip at the start");
  app->add_option("--series", in.series, "DICOM folder: the SeriesInstanceUID to read (when it holds several)");
}

void add_segment_options(CLI::App* app, InputOptions& in) {
  auto* t = app->add_option("--threshold", in.threshold, "object = value >= T (default: value > 0)");
  auto* l = app->add_option("--label", in.label, "object = value == L");
  t->excludes(l);
  l->excludes(t);
}

void add_label_flags(CLI::App* app, LabelFlags& f, InputOptions& in) {
  (void)in;
  auto* all = app->add_flag("--all-labels", f.all,
                            "every label of a label map (0 is background): -o is a folder that gets label_<L>.json "
                            "for each and labels.json");
  auto* list = app->add_option("--labels", f.list, "only these labels, as 3,7-12 (implies --all-labels)");
  app->add_option("--max-labels", f.max_labels, "refuse a label map with more labels than this")->capture_default_str();
  for (auto* o : {all, list}) o->excludes("--label")->excludes("--threshold");
}

void run_label_folder(const std::string& command, const InputOptions& in, const std::string& out, LabelFlags flags,
                      LabelMapOptions opt, const OutputSwitches& sw) {
  if (!flags.list.empty()) opt.labels = LabelSet::parse(flags.list);
  opt.max_labels = flags.max_labels;
  opt.validate();
  if (is_tree_file(in.path)) throw InvalidArgument("--all-labels reads a label map, not a tree file: '" + in.path + "'");
  if (out.ends_with(".json")) throw InvalidArgument("with --all-labels, -o is a folder: '" + out + "'");
  check_not_input(out);
  TerminalProgress progress(sw.quiet);
  Timings t;
  VolumeSource src = in.source();
  const AnyGrid volume = read_source(src, &t);
  const LabelFolder folder = write_label_folder(out, volume, opt, progress, &t);
  progress.finish();
  std::size_t written = 0, nodes = 0, joints = 0;
  for (const auto& l : folder.labels)
    if (l.skipped.empty()) ++written, nodes += l.nodes, joints += l.joints;
  const std::size_t skipped = folder.labels.size() - written;
  if (sw.json) {
    nlohmann::json labels = nlohmann::json::array();
    for (const auto& l : folder.labels) {
      nlohmann::json e = {{"label", l.entry.label}, {"voxels", l.entry.voxels}, {"nodes", l.nodes}, {"pieces", l.pieces}};
      if (opt.rig) e["joints"] = l.joints;
      if (!l.skipped.empty()) e["skipped"] = l.skipped;
      labels.push_back(std::move(e));
    }
    print_json({{"command", command},
                {"input", in.path},
                {"output", out},
                {"labels", folder.labels.size()},
                {"written", written},
                {"skipped", skipped},
                {"nodes", nodes},
                {"index", (std::filesystem::path(out) / "labels.json").string()},
                {"per_label", std::move(labels)},
                {"timings", t.to_json()}});
  } else if (!sw.quiet) {
    std::cerr << counted(std::uint64_t(folder.labels.size()), "label") << " -> " << counted(std::uint64_t(written), "tree")
              << " (" << counted(std::uint64_t(opt.rig ? joints : nodes), opt.rig ? "joint" : "node") << ")";
    if (skipped) std::cerr << ", " << skipped << " skipped (see labels.json)";
    std::cerr << " -> " << out << "\n";
  }
}

void add_switches(CLI::App* app, OutputSwitches& s, bool with_json) {
  if (with_json) app->add_flag("--json", s.json, "print a machine-readable summary on stdout");
  app->add_flag("-q,--quiet", s.quiet, "no progress on stderr");
}

TerminalProgress::TerminalProgress(bool quiet) : active_(!quiet && ::isatty(2)) {}

TerminalProgress::~TerminalProgress() { finish(); }

void TerminalProgress::update(std::string_view stage, double fraction) {
  if (!active_) return;
  std::lock_guard<std::mutex> lock(mu_);
  const int pct = int(std::lround(std::clamp(fraction, 0.0, 1.0) * 100));
  const auto now = std::chrono::steady_clock::now();
  if (stage == stage_ && pct == last_percent_) return;
  if (stage == stage_ && pct != 100 && now - last_ < std::chrono::milliseconds(80)) return;
  stage_ = std::string(stage);
  last_percent_ = pct;
  last_ = now;
  const int width = 30, filled = pct * width / 100;
  std::string bar(std::size_t(filled), '#');
  bar.append(std::size_t(width - filled), '-');
  std::fprintf(stderr, "\r%-12s [%s] %3d%%", stage_.c_str(), bar.c_str(), pct);
  std::fflush(stderr);
}

void TerminalProgress::finish() {
  if (!active_) return;
  std::lock_guard<std::mutex> lock(mu_);
  if (last_percent_ >= 0) std::fprintf(stderr, "\r%-60s\r", "");
  last_percent_ = -1;
  stage_.clear();
}

void add_metric_option(CLI::App* app, std::string& metric) {
  app->add_option("--metric", metric,
                  "distance metric: chamfer (<3,4,5>, weights follow anisotropic spacing) | euclidean (exact, mm)")
      ->check(CLI::IsMember({"chamfer", "euclidean"}))
      ->capture_default_str();
}

nlohmann::json geometry_json(const Geometry& g) {
  return {{"dims", g.dims}, {"spacing", g.spacing}, {"origin", g.origin}, {"direction", g.direction}};
}

void print_json(const nlohmann::json& j) { std::cout << j.dump(2) << std::endl; }

nlohmann::json clip_source_json(const ClipSource& how) {
  if (!how.retargeted) return nullptr;
  nlohmann::json mapped = nlohmann::json::object();
  for (const auto& [s, r] : how.mapped) mapped[s] = r;
  return {{"map", how.map}, {"mapped", mapped}, {"skipped", how.skipped}, {"root_scale", how.root_scale}};
}

void add_path_options(CLI::App* app, PathOptions& opt) {
  app->add_option("--step", opt.step, "sample spacing along the centreline, mm")->capture_default_str();
  app->add_option("--clearance", opt.clearance, "least distance from the wall, as a fraction of the local radius")
      ->capture_default_str();
  app->add_option("--smoothing", opt.smoothing, "smoothing sigma, as a fraction of the local radius (0 = none)")
      ->capture_default_str();
}

std::pair<int, int> parse_size(const std::string& s) {
  const auto x = s.find_first_of("xX");
  try {
    if (x == std::string::npos) throw std::invalid_argument("x");
    std::size_t a = 0, b = 0;
    const long w = std::stol(s.substr(0, x), &a), h = std::stol(s.substr(x + 1), &b);
    if (a != x || b != s.size() - x - 1) throw std::invalid_argument("x");
    if (w < 1 || h < 1 || w > 16384 || h > 16384)
      throw InvalidArgument("--size " + s + ": width and height must be in 1..16384");
    return {int(w), int(h)};
  } catch (const std::logic_error&) {
    throw InvalidArgument("--size must be WIDTHxHEIGHT, e.g. 512x512 (got '" + s + "')");
  }
}

}  // namespace voxrig::cli
