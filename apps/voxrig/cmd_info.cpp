#include <iostream>

#include "common.hpp"
#include "voxrig/io/dicom_io.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

namespace {

struct InfoArgs {
  InputOptions in;
  OutputSwitches sw;
};

// A skeleton-tree file: its nodes, components, leaves and branch nodes, and its parameters.
void info_of_tree(const InfoArgs& o, Timings& tm) {
  const std::string& p = o.in.path;
  const SkeletonTree t = tm.time("read", [&] { return read_tree(p); });
  std::size_t leaves = 0, branches = 0;
  const auto adj = t.adjacency();
  for (const auto& a : adj) leaves += a.size() == 1, branches += a.size() > 2;
  nlohmann::json j = {{"input", p},
                      {"kind", "skeleton-tree"},
                      {"grid", geometry_json(t.grid)},
                      {"nodes", t.nodes.size()},
                      {"components", t.components()},
                      {"root", t.root},
                      {"leaves", leaves},
                      {"branch_nodes", branches},
                      {"thinness", t.thinness},
                      {"alpha", t.alpha},
                      {"lossless", t.lossless},
                      {"timings", tm.to_json()}};
  if (o.sw.json) {
    print_json(j);
  } else {
    std::cout << p << ": skeleton tree, " << counted(t.nodes.size(), "node") << ", " << t.components()
              << " component(s), " << leaves << " leaves, " << branches << " branch nodes\n"
              << "  grid " << t.grid.dims[0] << "x" << t.grid.dims[1] << "x" << t.grid.dims[2]
              << ", thinness " << t.thinness << ", alpha " << t.alpha
              << (t.lossless ? ", lossless" : "") << "\n";
  }
}

// The series of a DICOM folder (null for other inputs). True when the folder holds several and
// none was chosen: they are listed for the user to pick one, and nothing more is read.
bool dicom_series_of(const InfoArgs& o, const std::string& format, nlohmann::json& series) {
  const std::string& p = o.in.path;
  series = nullptr;
  if (format == "dicom" && std::filesystem::is_directory(p)) {
    const auto list = list_dicom_series(p);
    series = nlohmann::json::array();
    for (const auto& s : list) series.push_back({{"uid", s.uid}, {"files", s.files}, {"description", s.description}});
    if (list.size() > 1 && o.in.series.empty()) {  // list them; the user picks one with --series
      if (o.sw.json) {
        print_json({{"input", p}, {"kind", "dicom-folder"}, {"series", series}});
      } else {
        std::cout << p << ": " << list.size() << " DICOM series (choose one with --series UID)\n";
        for (const auto& s : list)
          std::cout << "  " << s.uid << "  " << s.files << " files" << (s.description.empty() ? "" : "  " + s.description) << "\n";
      }
      return true;
    }
  }
  return false;
}

// The text summary of a volume (what --json gives as fields).
void print_volume_info(const std::string& p, const std::string& format, const AnyGrid& v, const NonFinite& nf,
                       std::size_t n, const std::optional<Box3>& box, const std::optional<std::vector<LabelCount>>& labels) {
  const Geometry& g = geometry_of(v);
  const auto range = value_range(v);
  std::cout << p << ": " << format << ", " << to_string(type_of(v)) << ", "
            << g.dims[0] << "x" << g.dims[1] << "x" << g.dims[2] << " voxels\n"
            << "  spacing  " << g.spacing[0] << " " << g.spacing[1] << " " << g.spacing[2] << " mm\n"
            << "  origin   " << no_negative_zero(g.origin[0]) << " " << no_negative_zero(g.origin[1]) << " "
            << no_negative_zero(g.origin[2]) << " mm\n"
            << "  direction";
  for (double d : g.direction) std::cout << " " << no_negative_zero(d);
  std::cout << "\n  values   " << range[0] << " .. " << range[1] << "\n"
            << (nf.count ? "  non-finite " + counted(nf.count, "voxel") + " (use --threshold)\n" : "")
            << "  object   " << counted(n, "voxel");
  if (box)
    std::cout << " in [" << box->lo[0] << ".." << box->hi[0] << "] x [" << box->lo[1] << ".."
              << box->hi[1] << "] x [" << box->lo[2] << ".." << box->hi[2] << "]";
  std::cout << "\n";
  // Over 64 values that fill their whole range read as a grey image: say so in one line.
  const bool grey_like = labels && labels->size() > 64 &&
                         labels->back().label - labels->front().label + 1 == double(labels->size());
  if (grey_like) {
    std::cout << "  distinct " << labels->size() << " values, every one from " << value_text(labels->front().label) << " to "
              << value_text(labels->back().label) << " (a grey image; if it is a label map, --json lists them with voxel counts)\n";
  } else if (labels) {
    std::cout << "  labels   " << labels->size() << " present:";
    for (std::size_t i = 0; i < labels->size() && i < 12; ++i)
      std::cout << (i ? ", " : " ") << value_text((*labels)[i].label) << " (" << counted((*labels)[i].voxels, "voxel") << ")";
    if (labels->size() > 12) std::cout << ", ... " << value_text(labels->back().label) << " (--json lists all)";
    std::cout << "\n";
  }
}

void run_info(const InfoArgs& o) {
  const std::string& p = o.in.path;
  Timings tm;
  if (is_tree_file(p)) return info_of_tree(o, tm);
  const ReadOptions ro = o.in.read_options();
  const std::string format = source_format(p, ro);
  nlohmann::json series;
  if (dicom_series_of(o, format, series)) return;
  const AnyGrid v = read_source(o.in.source(), &tm);
  const Geometry& g = geometry_of(v);
  const NonFinite nf = non_finite(v);
  const bool usable = nf.count == 0 || o.in.threshold.has_value();
  const auto range = value_range(v);
  const Mask m = usable ? segment(v, o.in.rule()) : Mask(g, 0);
  const std::size_t n = count_nonzero(m);
  const auto box = bounding_box(m);
  nlohmann::json j = {{"input", p},
                      {"kind", "volume"},
                      {"format", format},
                      {"type", to_string(type_of(v))},
                      {"grid", geometry_json(g)},
                      {"voxels", g.voxel_count()},
                      {"min", range[0]},
                      {"max", range[1]},
                      {"object_voxels", usable ? nlohmann::json(n) : nlohmann::json(nullptr)},
                      {"non_finite", nf.count}};
  if (!series.is_null()) {
    j["series"] = series;
    j["series_uid"] = o.in.series.empty() ? series[0]["uid"] : nlohmann::json(o.in.series);
  }
  // An integer volume of few distinct values is a label map (or a mask): its labels, sorted,
  // with their voxel counts (text: the first ones; --json: all of them).
  const auto labels = label_counts(v, 10000);
  j["labels"] = nullptr;
  if (labels) {
    j["labels"] = nlohmann::json::array();
    for (const auto& l : *labels)  // integer volumes: integer labels
      j["labels"].push_back({{"label", static_cast<long long>(l.label)}, {"voxels", l.voxels}});
  }
  if (box) j["bounding_box"] = {{"lo", box->lo}, {"hi", box->hi}};
  else j["bounding_box"] = nullptr;
  j["timings"] = tm.to_json();
  if (o.sw.json) {
    print_json(j);
    return;
  }
  print_volume_info(p, format, v, nf, n, box, labels);
}

}  // namespace

void register_info(CLI::App& app) {
  auto o = std::make_shared<InfoArgs>();
  auto* c = app.add_subcommand("info", "describe a volume (or a skeleton-tree .json)");
  c->add_option("input", o->in.path, "volume or TREE.json")->required();
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] { run_info(*o); });
}

}  // namespace voxrig::cli
