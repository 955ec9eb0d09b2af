#pragma once
// Shared plumbing of the voxrig subcommands: input options, the terminal progress bar, stage
// timings and the --json summary. Subcommands only parse flags and call the library.
#include <CLI/CLI.hpp>
#include <chrono>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/pipeline/labels.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::cli {

/// Flags every command that reads a volume accepts: the library's SourceRequest, filled by
/// add_raw_options() and add_segment_options(), and turned into read options and a rule by the
/// library (voxrig/pipeline/skeletonize.hpp), as the editor and the Python module do.
struct InputOptions : SourceRequest {
  ReadOptions read_options() const { return source().read; }
  SegmentRule rule() const { return source().rule; }
  VolumeSource source() const {
    return source_for(*this, {.dims = "--dims", .type = "--type", .spacing = "--spacing", .big_endian = "--big-endian",
                              .header_bytes = "--header-bytes", .threshold = "--threshold", .label = "--label"});
  }
};

void add_raw_options(CLI::App* app, InputOptions& in);
void add_segment_options(CLI::App* app, InputOptions& in);
/// --metric chamfer|euclidean into `metric`.
void add_metric_option(CLI::App* app, std::string& metric);

/// --step, --clearance and --smoothing of the centreline commands.
void add_path_options(CLI::App* app, PathOptions& opt);

/// Common output switches.
struct OutputSwitches {
  bool json = false;
  bool quiet = false;
};
void add_switches(CLI::App* app, OutputSwitches& s, bool with_json = true);

/// After Ctrl-C, main's watchdog ends a command that has not stopped within 0.6 s (exit 130,
/// staging removed). A command that stops itself in its own time (the editor, which lets
/// exports finish) turns that off.
bool hard_stop_enabled();
void disable_hard_stop();

/// A progress bar on stderr when it is a terminal and --quiet is off; silent otherwise.
class TerminalProgress : public Progress {
 public:
  explicit TerminalProgress(bool quiet);
  ~TerminalProgress() override;
  void update(std::string_view stage, double fraction) override;
  void finish();

 private:
  bool active_;
  std::mutex mu_;
  std::string stage_;
  int last_percent_ = -1;
  std::chrono::steady_clock::time_point last_;
};

/// --all-labels, --labels and --max-labels of `skeleton` and `rig`.
struct LabelFlags {
  bool all = false;
  std::string list;  // "3,7-12"
  std::size_t max_labels = 65535;
  bool on() const { return all || !list.empty(); }
};
void add_label_flags(CLI::App* app, LabelFlags& f, InputOptions& in);
/// Every label's tree (or rig, when opt.rig is set) into the folder `out`, and the summary
/// (--json, or one line on stderr).
void run_label_folder(const std::string& command, const InputOptions& in, const std::string& out, LabelFlags flags,
                      LabelMapOptions opt, const OutputSwitches& sw);

/// "WIDTHxHEIGHT" (1..16384 each) for --size; throws InvalidArgument.
std::pair<int, int> parse_size(const std::string& s);

/// JSON for a geometry.
nlohmann::json geometry_json(const Geometry& g);
/// Prints one JSON object on stdout.
void print_json(const nlohmann::json& j);
/// How an animation found its rig, for --json: null when read exactly, else the map used, the
/// mapped and the skipped joints and the root motion's scale.
nlohmann::json clip_source_json(const ClipSource& how);

// Registration of every subcommand (one file each).
void register_generate(CLI::App& app);
void register_info(CLI::App& app);
void register_distance(CLI::App& app);
void register_skeleton(CLI::App& app);
void register_reconstruct(CLI::App& app);
void register_compare(CLI::App& app);
void register_demo(CLI::App& app);
void register_render(CLI::App& app);
void register_figure(CLI::App& app);
void register_report(CLI::App& app);
void register_joints(CLI::App& app);
void register_rig(CLI::App& app);
void register_blender_addon(CLI::App& app);
void register_pose(CLI::App& app);
void register_animate(CLI::App& app);
void register_export(CLI::App& app);
void register_convert(CLI::App& app);
void register_path(CLI::App& app);
void register_centerlines(CLI::App& app);
void register_compress(CLI::App& app);  // compress and decompress
void register_smooth(CLI::App& app);
void register_model(CLI::App& app);
void register_morph(CLI::App& app);
void register_simulate(CLI::App& app);
void register_edit(CLI::App& app);

}  // namespace voxrig::cli
