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
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::cli {

/// Flags every command that reads a volume accepts.
struct InputOptions {
  std::string path;
  std::vector<int> dims;         // .raw only
  std::string type;              // .raw only
  std::vector<double> spacing;   // .raw only
  bool big_endian = false;       // .raw only
  std::size_t header_bytes = 0;  // .raw only
  std::string series;            // DICOM folder with several series
  std::optional<double> threshold;
  std::optional<double> label;

  ReadOptions read_options() const;
  SegmentRule rule() const;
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

/// Reads, segments and skeletonises a volume (DT, then the skeletal voxels), with the timings;
/// an empty object or an empty skeleton is an InvalidData naming the cause.
Skeleton skeleton_from_volume(const InputOptions& in, const SkeletonOptions& so, Progress& progress, Timings& t);
/// The same from a volume already read (in gives the segmentation rule and the name).
Skeleton skeleton_from_grid(const AnyGrid& v, const InputOptions& in, const SkeletonOptions& so, Progress& progress,
                            Timings& t);

/// The same from the object already segmented (in gives the name).
Skeleton skeleton_from_mask(const Mask& m, const InputOptions& in, const SkeletonOptions& so, Progress& progress,
                            Timings& t);
/// IN as a tree: a TREE.json is read; a volume is segmented, skeletonised and its tree built.
SkeletonTree tree_from_input(const InputOptions& in, const SkeletonOptions& so, const TreeOptions& to,
                             Progress& progress, Timings& t);
bool is_tree_path(const std::string& path);
/// "WIDTHxHEIGHT" (1..16384 each) for --size; throws InvalidArgument.
std::pair<int, int> parse_size(const std::string& s);

/// Reads and segments a volume (timed as "read" and "segment"); an empty object is an
/// InvalidData naming the input.
Mask mask_from_input(const InputOptions& in, Timings& t);
/// Loads a volume with the input options and reports what it read on failure.
AnyGrid load_volume(const InputOptions& in);
/// JSON for a geometry.
nlohmann::json geometry_json(const Geometry& g);
/// Prints one JSON object on stdout.
void print_json(const nlohmann::json& j);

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

}  // namespace voxrig::cli
