// Every label of a label map at once (see labels.hpp).
#include "voxrig/pipeline/labels.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <fstream>
#include <limits>
#include <mutex>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig {

namespace {

std::int64_t parse_label(std::string_view part, std::string_view whole) {
  std::int64_t v = 0;
  const char* b = part.data();
  const char* e = part.data() + part.size();
  const auto [p, ec] = std::from_chars(b, e, v);
  if (part.empty() || ec != std::errc() || p != e)
    throw InvalidArgument("'" + std::string(whole) + "' is not a list of labels and ranges (as 3,7-12)");
  return v;
}

// One x-run of a label: row (y + ny * z) and [x0, x0 + len).
struct Run {
  std::uint32_t row;
  std::int32_t x0, len;
};

struct LabelRuns {
  LabelEntry entry;
  std::vector<Run> runs;
};

void grow(Box3& b, int x0, int x1, int y, int z, bool first) {
  if (first) {
    b.lo = {x0, y, z};
    b.hi = {x1, y, z};
    return;
  }
  b.lo[0] = std::min(b.lo[0], x0), b.hi[0] = std::max(b.hi[0], x1);
  b.lo[1] = std::min(b.lo[1], y), b.hi[1] = std::max(b.hi[1], y);
  b.lo[2] = std::min(b.lo[2], z), b.hi[2] = std::max(b.hi[2], z);
}

std::string type_refusal(const AnyGrid& volume) {
  return "a label map holds integer labels; this volume holds " + std::string(to_string(type_of(volume))) +
         " values (pick one object with --threshold instead)";
}

std::string too_many(std::size_t max_labels) {
  return "the volume holds more than " + std::to_string(max_labels) +
         " labels: raise --max-labels (max_labels= in Python) if it is a label map";
}

// The one pass: runs of equal non-zero value, filed by label. `keep_runs` false counts only.
std::vector<LabelRuns> collect(const AnyGrid& volume, std::size_t max_labels, bool keep_runs) {
  return std::visit(
      [&](const auto& g) -> std::vector<LabelRuns> {
        using T = typename std::decay_t<decltype(g)>::value_type;
        if constexpr (std::is_floating_point_v<T>) {
          throw InvalidArgument(type_refusal(volume));
        } else {
          const int nx = g.nx(), ny = g.ny(), nz = g.nz();
          if (std::uint64_t(ny) * std::uint64_t(nz) > std::numeric_limits<std::uint32_t>::max())
            throw InvalidArgument("a label map of over 2^32 rows is not supported");
          std::vector<LabelRuns> labels;
          // Label -> slot: a table for 8- and 16-bit voxels, a hash map otherwise; the last
          // label seen is cached (runs of one label follow each other along a row and down).
          constexpr bool small = sizeof(T) <= 2;
          constexpr long lo = long(std::numeric_limits<T>::min());
          std::vector<std::int32_t> table;
          if constexpr (small) table.assign(std::size_t(long(std::numeric_limits<T>::max()) - lo + 1), -1);
          std::unordered_map<T, std::int32_t> slots;
          T last_value = T(0);
          std::int32_t last_slot = -1;
          auto slot_of = [&](T v) -> std::int32_t {
            if (v == last_value && last_slot >= 0) return last_slot;
            std::int32_t* s;
            if constexpr (small) {
              s = &table[std::size_t(long(v) - lo)];
            } else {
              s = &slots.try_emplace(v, -1).first->second;
            }
            if (*s < 0) {
              if (labels.size() >= max_labels) throw InvalidArgument(too_many(max_labels));
              *s = std::int32_t(labels.size());
              labels.push_back({{std::int64_t(v), 0, {}}, {}});
            }
            last_value = v, last_slot = *s;
            return *s;
          };
          const T* d = g.data();
          for (int z = 0; z < nz; ++z) {
            for (int y = 0; y < ny; ++y) {
              const T* row = d + g.index(0, y, z);
              const std::uint32_t r = std::uint32_t(y) + std::uint32_t(ny) * std::uint32_t(z);
              for (int x = 0; x < nx;) {
                const T v = row[x];
                int e = x + 1;
                while (e < nx && row[e] == v) ++e;
                if (v != T(0)) {
                  LabelRuns& L = labels[std::size_t(slot_of(v))];
                  grow(L.entry.box, x, e - 1, y, z, L.entry.voxels == 0);
                  L.entry.voxels += std::uint64_t(e - x);
                  if (keep_runs) L.runs.push_back({r, x, e - x});
                }
                x = e;
              }
            }
          }
          std::sort(labels.begin(), labels.end(),
                    [](const LabelRuns& a, const LabelRuns& b) { return a.entry.label < b.entry.label; });
          return labels;
        }
      },
      volume);
}

// The label's voxels as a mask over its box; the geometry's origin is the box corner's.
Mask box_mask(const LabelRuns& L, const Geometry& grid) {
  const Box3& b = L.entry.box;
  Geometry g = grid;
  g.dims = {b.hi[0] - b.lo[0] + 1, b.hi[1] - b.lo[1] + 1, b.hi[2] - b.lo[2] + 1};
  const Vec3 o = grid.index_to_world(Vec3(b.lo[0], b.lo[1], b.lo[2]));
  g.origin = {o.x(), o.y(), o.z()};
  Mask m(g);
  const std::uint32_t ny = std::uint32_t(grid.dims[1]);
  for (const Run& r : L.runs) {
    const int y = int(r.row % ny) - b.lo[1], z = int(r.row / ny) - b.lo[2];
    std::fill_n(m.data() + m.index(r.x0 - b.lo[0], y, z), r.len, std::uint8_t(1));
  }
  return m;
}

// 26-connected pieces of a label from its runs (raster order), by union-find: each run joins
// the runs of the four rows before it ((y-1, z), and y-1, y, y+1 of z-1) that overlap it or touch
// it diagonally. O(runs).
std::size_t pieces_of(const LabelRuns& L, int ny) {
  const std::vector<Run>& runs = L.runs;
  const Box3& b = L.entry.box;
  const int by = b.hi[1] - b.lo[1] + 1, bz = b.hi[2] - b.lo[2] + 1;
  // First run of each row of the box (rows in box raster order), runs.size() past the end.
  std::vector<std::uint32_t> first(std::size_t(by) * std::size_t(bz) + 1, std::uint32_t(runs.size()));
  auto row_of = [&](const Run& r) {
    const int y = int(r.row % std::uint32_t(ny)) - b.lo[1], z = int(r.row / std::uint32_t(ny)) - b.lo[2];
    return std::size_t(y) + std::size_t(by) * std::size_t(z);
  };
  for (std::size_t i = runs.size(); i-- > 0;) first[row_of(runs[i])] = std::uint32_t(i);
  for (std::size_t r = first.size() - 1; r-- > 0;) first[r] = std::min(first[r], first[r + 1]);
  std::vector<std::uint32_t> up(runs.size());
  for (std::size_t i = 0; i < up.size(); ++i) up[i] = std::uint32_t(i);
  auto find = [&](std::uint32_t x) {
    while (up[x] != x) x = up[x] = up[up[x]];
    return x;
  };
  std::size_t pieces = runs.size();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::size_t row = row_of(runs[i]);
    const int y = int(row % std::size_t(by)), z = int(row / std::size_t(by));
    const int a0 = runs[i].x0 - 1, a1 = runs[i].x0 + runs[i].len;  // touching: [x0 - 1, x0 + len]
    const std::array<std::array<int, 2>, 4> near = {{{y - 1, z}, {y - 1, z - 1}, {y, z - 1}, {y + 1, z - 1}}};
    for (const auto& [yy, zz] : near) {
      if (yy < 0 || zz < 0 || yy >= by) continue;
      const std::size_t nr = std::size_t(yy) + std::size_t(by) * std::size_t(zz);
      for (std::uint32_t k = first[nr]; k < first[nr + 1]; ++k) {
        const Run& o = runs[k];
        if (o.x0 > a1) break;
        if (o.x0 + o.len - 1 < a0) continue;
        const std::uint32_t p = find(std::uint32_t(i)), q = find(k);
        if (p != q) up[p] = q, --pieces;
      }
    }
  }
  return pieces;
}

// A skeleton's voxels moved by `delta`, onto `grid`.
Skeleton shifted(Skeleton s, const Index3& delta, const Geometry& grid) {
  s.grid = grid;
  for (SkeletalVoxel& v : s.voxels)
    for (int a = 0; a < 3; ++a) v.voxel[std::size_t(a)] += delta[std::size_t(a)];
  return s;
}

std::int64_t key(std::int64_t v) { return v; }
std::int64_t key(const LabelRuns& L) { return L.entry.label; }

LabelTree one_label(const LabelRuns& L, const Geometry& grid, const LabelMapOptions& opt, const ResolvedSkeleton& r,
                    Progress& progress) {
  LabelTree out;
  out.entry = L.entry;
  const Mask m = box_mask(L, grid);
  out.pieces = pieces_of(L, grid.dims[1]);
  const Index3 lo = L.entry.box.lo;
  try {
    const ObjectField f = field_from_mask(m, r, progress, nullptr, "label " + std::to_string(L.entry.label));
    const Skeleton s = skeleton_from_field(f, r, progress, nullptr);
    out.skeletal_voxels = s.voxels.size();
    // The tree is built on full-grid indexes: the very input `--label L` gives the MST.
    SkeletonTree tree = build_skeleton_tree(shifted(s, lo, grid), opt.tree, progress);
    if (opt.rig) {
      // The rig bridges through the object on the whole grid (its paths and pieces, in full-grid
      // indexes, so that its arithmetic is the whole-grid rig's to the last bit). The mask is
      // zero pages but for the label's box (calloc maps them lazily), and the radii are the box
      // field's, moved.
      const std::size_t n = grid.voxel_count();
      std::shared_ptr<std::uint8_t> zeros(static_cast<std::uint8_t*>(std::calloc(n, 1)), std::free);
      if (!zeros) throw OverBudget("cannot map a " + format_bytes(n) + " mask for label " + std::to_string(L.entry.label));
      Mask full = Mask::borrow(grid, zeros.get(), zeros);
      for (const Run& r : L.runs)
        std::fill_n(full.data() + full.index(r.x0, int(r.row % std::uint32_t(grid.dims[1])), int(r.row / std::uint32_t(grid.dims[1]))),
                    r.len, std::uint8_t(1));
      RestObject obj;
      obj.mask = &full;
      if (f.metric.kind == MetricKind::euclidean)
        obj.radius = [&f, lo](const Index3& v) { return euclidean_radius(f.euclidean.at2(v[0] - lo[0], v[1] - lo[1], v[2] - lo[2])); };
      else
        obj.radius = [&f, lo](const Index3& v) { return double(f.chamfer.at(v[0] - lo[0], v[1] - lo[1], v[2] - lo[2])); };
      tree = build_rig(tree, *opt.rig, &obj, progress);
    }
    out.nodes = tree.nodes.size();
    out.joints = tree.rig ? tree.rig->joints.size() : 0;
    out.tree = std::move(tree);
  } catch (const OverBudget&) {
    throw;
  } catch (const InvalidData& e) {
    out.skipped = e.what();
  }
  return out;
}

}  // namespace

LabelSet LabelSet::parse(std::string_view text) {
  LabelSet s;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    std::string_view part = text.substr(at, comma - at);
    while (!part.empty() && part.front() == ' ') part.remove_prefix(1);
    while (!part.empty() && part.back() == ' ') part.remove_suffix(1);
    // A dash after the first character separates a range (a leading one is a minus sign).
    const std::size_t dash = part.size() > 1 ? part.find('-', 1) : std::string_view::npos;
    if (dash == std::string_view::npos) {
      const std::int64_t v = parse_label(part, text);
      s.ranges_.push_back({v, v});
    } else {
      const std::int64_t a = parse_label(part.substr(0, dash), text), b = parse_label(part.substr(dash + 1), text);
      if (b < a) throw InvalidArgument("'" + std::string(part) + "': a range A-B needs A <= B");
      s.ranges_.push_back({a, b});
    }
    at = comma + 1;
  }
  return s;
}

bool LabelSet::contains(std::int64_t label) const {
  for (const auto& [a, b] : ranges_)
    if (label >= a && label <= b) return true;
  return false;
}

void LabelMapOptions::validate() const {
  skeleton.validate();
  tree.validate();
  if (rig) rig->validate();
  if (max_labels == 0) throw InvalidArgument("max_labels must be at least 1");
}

std::vector<LabelEntry> label_entries(const AnyGrid& volume, std::size_t max_labels) {
  std::vector<LabelEntry> out;
  for (auto& L : collect(volume, max_labels, false)) out.push_back(L.entry);
  return out;
}

std::vector<LabelEntry> label_trees(const AnyGrid& volume, const LabelMapOptions& opt,
                                    const std::function<void(LabelTree&&)>& sink, Progress& progress, Timings* timings) {
  opt.validate();
  const Geometry& grid = geometry_of(volume);
  const ResolvedSkeleton r = opt.skeleton.resolve(grid);  // every label's box has the grid's spacing
  auto pass = [&] { return collect(volume, opt.max_labels, true); };
  std::vector<LabelRuns> all = timings ? timings->time("label_runs", pass) : pass();
  std::uint64_t run_bytes = 0, runs = 0;
  for (const auto& L : all) run_bytes += L.runs.capacity() * sizeof(Run), runs += L.runs.size();
  check_memory(run_bytes, "the label map's run list (" + counted(runs, "run") + ")");
  std::vector<LabelRuns> picked;
  if (opt.labels) {
    std::vector<LabelCount> counts;
    for (const auto& L : all) counts.push_back({double(L.entry.label), L.entry.voxels});
    // Every single label named must be present (a range may span absent ones).
    std::vector<std::int64_t> absent;
    for (const auto& [a, b] : opt.labels->ranges())
      if (a == b && !std::binary_search(all.begin(), all.end(), a,
                                        [](const auto& x, const auto& y) { return key(x) < key(y); }))
        absent.push_back(a);
    if (!absent.empty()) {
      std::string names;
      for (std::size_t i = 0; i < absent.size() && i < 8; ++i) names += (i ? ", " : "") + std::to_string(absent[i]);
      if (absent.size() > 8) names += ", ...";
      throw InvalidArgument(counted(std::uint64_t(absent.size()), "label") + " asked for " +
                            (absent.size() == 1 ? "is" : "are") + " not in the volume (" + names + "); it holds " +
                            describe_labels(counts));
    }
    for (auto& L : all)
      if (opt.labels->contains(L.entry.label)) picked.push_back(std::move(L));
    if (picked.empty()) throw InvalidArgument("no label of the volume is in the list; it holds " + describe_labels(counts));
  } else {
    picked = std::move(all);
    if (picked.empty()) throw InvalidData("the volume holds no label but 0 (background)");
  }
  all.clear();

  std::vector<LabelEntry> entries;
  for (const auto& L : picked) entries.push_back(L.entry);
  // Largest box first, so the long ones do not start last.
  std::vector<std::size_t> order(picked.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto box_voxels = [&](std::size_t i) {
    const Box3& b = picked[i].entry.box;
    return std::uint64_t(b.hi[0] - b.lo[0] + 1) * std::uint64_t(b.hi[1] - b.lo[1] + 1) * std::uint64_t(b.hi[2] - b.lo[2] + 1);
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return box_voxels(a) > box_voxels(b); });

  std::mutex sink_mu;
  std::atomic<std::size_t> done{0};
  const std::size_t n = order.size();
  auto run = [&] {
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t k) {
      progress.check();
      LabelRuns& L = picked[order[k]];
      LabelTree t = one_label(L, grid, opt, r, null_progress());
      std::vector<Run>().swap(L.runs);  // its runs are no longer needed
      {
        const std::lock_guard<std::mutex> lock(sink_mu);
        progress.check();
        sink(std::move(t));
      }
      progress.update("labels", double(++done) / double(n));
    });
  };
  if (timings)
    timings->time("skeletons", run);
  else
    run();
  return entries;
}

std::map<std::int64_t, LabelTree> label_trees(const AnyGrid& volume, const LabelMapOptions& opt, Progress& progress,
                                               Timings* timings) {
  std::map<std::int64_t, LabelTree> out;
  label_trees(
      volume, opt, [&](LabelTree&& t) { out.emplace(t.entry.label, std::move(t)); }, progress, timings);
  return out;
}

namespace {

std::string label_file(std::int64_t label) { return "label_" + std::to_string(label) + ".json"; }

nlohmann::json box_json(const Box3& b) { return {{"lo", b.lo}, {"hi", b.hi}}; }

}  // namespace

LabelFolder write_label_folder(const std::filesystem::path& dir, const AnyGrid& volume, const LabelMapOptions& opt,
                               Progress& progress, Timings* timings) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InvalidArgument("'" + dir.string() + "' is a file: the labels are written into a folder");
  opt.validate();
  // Checks before the folder is made, so a refused run leaves nothing.
  const Geometry& grid = geometry_of(volume);
  const ResolvedSkeleton r = opt.skeleton.resolve(grid);
  if (std::holds_alternative<Grid<float>>(volume) || std::holds_alternative<Grid<double>>(volume))
    throw InvalidArgument(type_refusal(volume));
  // A folder this call makes is removed again when it fails (a refused label list, Ctrl-C).
  struct MadeFolder {
    fs::path dir;
    bool made = false, keep = false;
    ~MadeFolder() {
      std::error_code e;
      if (made && !keep && fs::is_empty(dir, e)) fs::remove(dir, e);
    }
  } made{dir};
  made.made = fs::create_directories(dir, ec);
  if (ec) throw IoError("cannot create the folder '" + dir.string() + "': " + ec.message());
  AtomicOutput out(dir / "labels.json");
  LabelFolder folder;
  folder.dir = dir;
  folder.rig = opt.rig.has_value();
  double write_s = 0;
  label_trees(
      volume, opt,
      [&](LabelTree&& t) {
        Timings w;
        if (t.skipped.empty()) w.time("write", [&] { write_tree_in_place(out.staging() / label_file(t.entry.label), t.tree); });
        write_s += w.total();
        LabelTree summary = std::move(t);
        summary.tree = SkeletonTree();
        folder.labels.push_back(std::move(summary));
      },
      progress, timings);
  std::sort(folder.labels.begin(), folder.labels.end(),
            [](const LabelTree& a, const LabelTree& b) { return a.entry.label < b.entry.label; });
  Timings w;
  w.time("write", [&] {
    const Metric& m = r.metric;
    nlohmann::json j = {{"format", "voxrig-labels"},
                        {"version", 1},
                        {"grid", {{"dims", grid.dims}, {"spacing", grid.spacing}, {"origin", grid.origin}, {"direction", grid.direction}}},
                        {"metric", m.name()},
                        {"thinness", r.thinness},
                        {"alpha", opt.tree.alpha},
                        {"lossless", opt.skeleton.lossless},
                        {"rig", folder.rig}};
    nlohmann::json list = nlohmann::json::array();
    for (const LabelTree& t : folder.labels) {
      nlohmann::json e = {{"label", t.entry.label},
                          {"voxels", t.entry.voxels},
                          {"nodes", t.nodes},
                          {"pieces", t.pieces},
                          {"skeletal_voxels", t.skeletal_voxels},
                          {"box", box_json(t.entry.box)}};
      if (folder.rig) e["joints"] = t.joints;
      if (t.skipped.empty())
        e["file"] = label_file(t.entry.label);
      else
        e["skipped"] = t.skipped;
      list.push_back(std::move(e));
    }
    // One label a line: a folder of thousands of labels stays readable.
    j["labels"] = nlohmann::json::array();
    std::string text = j.dump(1);
    const std::string marker = "\"labels\": []";
    const std::size_t at = text.find(marker) + marker.size() - 1;
    std::string lines;
    for (std::size_t i = 0; i < list.size(); ++i) lines += std::string(i ? ",\n  " : "\n  ") + list[i].dump();
    text.insert(at, lines + "\n ");
    text += "\n";
    std::FILE* f = std::fopen(out.path().c_str(), "wb");
    if (!f) throw IoError("cannot open '" + (dir / "labels.json").string() + "' for writing");
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) throw IoError("cannot write '" + (dir / "labels.json").string() + "'");
    out.commit();
    made.keep = true;
  });
  if (timings) timings->add("write", write_s + w.total());
  return folder;
}

bool is_label_folder(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) && std::filesystem::is_regular_file(path / "labels.json", ec);
}

LabelFolder read_label_folder(const std::filesystem::path& dir) {
  const std::filesystem::path index = dir / "labels.json";
  if (!is_label_folder(dir)) throw IoError("'" + dir.string() + "' is not a label folder (no labels.json in it)");
  protect_input(index);
  std::ifstream f(index, std::ios::binary);
  if (!f) throw IoError("cannot read '" + index.string() + "'");
  const std::string where = "'" + index.string() + "'";
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidData(where + " is not JSON: " + e.what());
  }
  auto bad = [&](const std::string& place) { return InvalidData(where + ": " + place + " is missing or malformed"); };
  if (!j.is_object() || j.value("format", "") != "voxrig-labels") throw InvalidData(where + " is not a voxrig label index");
  if (!j.contains("labels") || !j["labels"].is_array()) throw bad("labels");
  LabelFolder out;
  out.dir = dir;
  out.rig = j.value("rig", false);
  std::size_t i = 0;
  for (const auto& e : j["labels"]) {
    const std::string place = "labels[" + std::to_string(i++) + "]";
    try {
      LabelTree t;
      t.entry.label = e.at("label").get<std::int64_t>();
      t.entry.voxels = e.at("voxels").get<std::uint64_t>();
      t.entry.box.lo = e.at("box").at("lo").get<Index3>();
      t.entry.box.hi = e.at("box").at("hi").get<Index3>();
      t.pieces = e.at("pieces").get<std::size_t>();
      t.skeletal_voxels = e.value("skeletal_voxels", std::size_t(0));
      t.nodes = e.at("nodes").get<std::size_t>();
      t.joints = e.value("joints", std::size_t(0));
      t.skipped = e.value("skipped", std::string());
      if (t.skipped.empty()) {
        const std::string file = e.at("file").get<std::string>();
        if (file != label_file(t.entry.label)) throw bad(place + ".file");
      }
      out.labels.push_back(std::move(t));
    } catch (const nlohmann::json::exception&) {
      throw bad(place);
    }
  }
  return out;
}

SkeletonTree read_label_tree(const LabelFolder& folder, const LabelTree& label) {
  if (!label.skipped.empty())
    throw InvalidData("label " + std::to_string(label.entry.label) + " has no tree: " + label.skipped);
  return read_tree(folder.dir / label_file(label.entry.label));
}

}  // namespace voxrig
