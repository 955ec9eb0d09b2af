// Real-scan stages: the Euclidean DT against the chamfer DT, tree files of a million nodes, and
// the skull CT (read -> skeleton -> tree -> lossless regrowth) with peak memory.
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <filesystem>
#include <random>

#include <unistd.h>

#include "io/isolate.hpp"
#include "volumes.hpp"
#include "voxrig/io/dicom_io.hpp"
#include "voxrig/io/raw_io.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "voxrig/tree/tree_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

// Exact Euclidean DT of the 256^3 ball on one core; items/s = voxels/s. SciPy's
// distance_transform_edt on the same volume: bench/compare_scipy.py.
static void BM_Euclidean_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const Mask& m = bench::ball256();
  for (auto _ : st) benchmark::DoNotOptimize(euclidean_field(m));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Euclidean_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

static void BM_Euclidean_Ball256_Anisotropic_2Cores(benchmark::State& st) {
  static const Mask m = [] {
    Mask b = bench::ball256();
    b.geometry().spacing = {0.957, 0.957, 1.5};
    return b;
  }();
  for (auto _ : st) benchmark::DoNotOptimize(euclidean_field(m));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Euclidean_Ball256_Anisotropic_2Cores)->Unit(benchmark::kMillisecond)->UseRealTime();

// The EDT in mm to a float32 grid, what `voxrig distance --metric euclidean` writes: the direct
// transform, whose only buffer is its output (bench/compare_peers.py times it beside seung-lab's
// edt). Then the same volume as the field the skeleton step uses, rounded to float32 after.
static void BM_Euclidean_Distance_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const Mask& m = bench::ball256();
  for (auto _ : st) benchmark::DoNotOptimize(euclidean_distance(m));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Euclidean_Distance_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

static void BM_Euclidean_FieldToGrid_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const Mask& m = bench::ball256();
  for (auto _ : st) benchmark::DoNotOptimize(euclidean_field(m).to_grid());
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Euclidean_FieldToGrid_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

// The segmentation rule at 256^3 on one core: uint8 > 0 into a new mask, int16 >= 226 (a CT's
// bone), and uint8 > 0 in place (the consuming overload the distance command uses).
static void BM_Segment_U8_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const AnyGrid v(bench::ball256());
  for (auto _ : st) benchmark::DoNotOptimize(segment_values(v));
  st.SetBytesProcessed(st.iterations() * int64_t(geometry_of(v).voxel_count()));
}
BENCHMARK(BM_Segment_U8_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_Segment_I16_Threshold_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  static const AnyGrid v = [] {
    const Mask& b = bench::ball256();
    Grid<std::int16_t> g(b.geometry());
    for (std::size_t i = 0; i < b.size(); ++i) g.values()[i] = std::int16_t(b.values()[i] ? 400 + int(i % 97) : -1000 + int(i % 53));
    return AnyGrid(std::move(g));
  }();
  for (auto _ : st) benchmark::DoNotOptimize(segment_values(v, SegmentRule::threshold(226)));
  st.SetItemsProcessed(st.iterations() * int64_t(geometry_of(v).voxel_count()));
}
BENCHMARK(BM_Segment_I16_Threshold_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_Segment_U8_InPlace_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  Mask m = bench::ball256();
  for (auto _ : st) {
    m = segment(AnyGrid(std::move(m)));  // the same buffer each round (a mask stays itself)
    benchmark::DoNotOptimize(m.data());
  }
  st.SetBytesProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Segment_U8_InPlace_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

// The lossless skeleton of a fat object: a ball of radius 72 in 160^3 at 1x1x2 mm, Euclidean
// (the medial axis and its safety net, which checks each voxel against the ball that wins at it)
// and weighted chamfer (whose safety net fills every kept ball).
static const Mask& fat_ball() {
  static const Mask m = [] {
    Geometry g;
    g.dims = {160, 160, 160};
    g.spacing = {1, 1, 2};
    Mask b(g);
    for (int k = 0; k < 160; ++k)
      for (int j = 0; j < 160; ++j)
        for (int i = 0; i < 160; ++i) b(i, j, k) = (i - 79.5) * (i - 79.5) + (j - 79.5) * (j - 79.5) + (k - 79.5) * (k - 79.5) <= 72.0 * 72.0;
    return b;
  }();
  return m;
}
static void BM_Skeleton_Lossless_Euclidean_FatBall(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(extract_skeleton(fat_ball(), {.lossless = true, .metric = MetricKind::euclidean}));
  st.SetItemsProcessed(st.iterations() * int64_t(fat_ball().size()));
}
BENCHMARK(BM_Skeleton_Lossless_Euclidean_FatBall)->Unit(benchmark::kMillisecond)->UseRealTime();

// The reader process that DICOM reading runs in (GDCM in a forked child, the volume handed back
// through a memory file): its fixed cost, and its cost for a 100 MB volume (200 slices of 512^2
// int16), which the parent copies straight out of the child's memory.
static void BM_ReaderProcess_Empty(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(detail::run_isolated("bench", [](detail::ChildChannel&) {}));
}
BENCHMARK(BM_ReaderProcess_Empty)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_ReaderProcess_100MB(benchmark::State& st) {
  const std::size_t bytes = std::size_t(512) * 512 * 200 * 2;
  std::vector<char> src(bytes, 7);
  for (auto _ : st) {
    auto r = detail::run_isolated("bench", [&](detail::ChildChannel& ch) { ch.write_large(src.data(), bytes); });
    // As a reader does: the destination is allocated once the child has its result.
    Geometry g;
    g.dims = {512, 512, 200};
    Grid<std::int16_t> dst(g, Grid<std::int16_t>::Uninitialized{});
    detail::ResultReader in(r);
    in.read(dst.data(), bytes);
    benchmark::DoNotOptimize(dst.data());
  }
  st.SetBytesProcessed(st.iterations() * int64_t(bytes));
}
BENCHMARK(BM_ReaderProcess_100MB)->Unit(benchmark::kMillisecond)->UseRealTime();

// Reading a VDB: the layout walk, OpenVDB's reader and the copy to a dense grid, for the 256^3
// ball as a float grid (voxrig's own file: blosc, 19,000 leaves).
namespace {
// A file in the temporary folder, named for this process, removed when the benchmark ends.
struct TempFile {
  fs::path path;
  TempFile(const TempFile&) = delete;
  explicit TempFile(const std::string& name) : path(fs::temp_directory_path() / ("voxrig-bench-" + std::to_string(::getpid()) + "-" + name)) {}
  ~TempFile() { fs::remove(path); }
};
}  // namespace

static void BM_ReadVdb_Ball256(benchmark::State& st) {
  static const TempFile file("ball256.vdb");
  static const bool written = [] {  // once
    const Mask& m = bench::ball256();
    Grid<float> f(m.geometry());
    for (std::size_t i = 0; i < m.size(); ++i) f.data()[i] = m.data()[i] ? 1.0f : 0.0f;
    write_volume(file.path, AnyGrid(std::move(f)));
    return true;
  }();
  (void)written;
  for (auto _ : st) benchmark::DoNotOptimize(read_volume(file.path));
  st.SetItemsProcessed(st.iterations() * int64_t(bench::ball256().size()));
}
BENCHMARK(BM_ReadVdb_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

// NRRD files at 512^3, read and written by `voxrig` (header, samples, the atomic rename): a
// uint8 mask (134 MB) and the float32 distances `voxrig distance` writes (537 MB), raw, to the
// page cache; bytes/s = voxel bytes. The gzip rows are for scale (zlib's deflate at its
// default level). Files live in the temporary folder and are removed at exit.
namespace {
const AnyGrid& nrrd_volume(bool f32) {
  static const AnyGrid mask = [] {
    Mask b = bench::ball512();
    b.geometry().spacing = {0.8, 0.8, 1.5};
    return AnyGrid(std::move(b));
  }();
  static const AnyGrid dist = [] { return AnyGrid(euclidean_distance(std::get<Mask>(mask))); }();
  return f32 ? dist : mask;
}
std::int64_t volume_bytes(const AnyGrid& v) { return std::int64_t(geometry_of(v).voxel_count() * voxel_size(type_of(v))); }
}  // namespace

static void BM_WriteNrrd_512(benchmark::State& st) {
  const AnyGrid& v = nrrd_volume(st.range(0) == 1);
  const TempFile file("write.nrrd");
  const WriteOptions opt{.compress = st.range(1) == 1};
  for (auto _ : st) write_volume(file.path, v, opt);
  st.SetBytesProcessed(st.iterations() * volume_bytes(v));
}
BENCHMARK(BM_WriteNrrd_512)->ArgNames({"f32", "gzip"})->Args({0, 0})->Args({1, 0})->Args({0, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_ReadNrrd_512(benchmark::State& st) {
  const AnyGrid& v = nrrd_volume(st.range(0) == 1);
  const TempFile file("read.nrrd");
  write_volume(file.path, v, WriteOptions{.compress = st.range(1) == 1});
  for (auto _ : st) benchmark::DoNotOptimize(read_volume(file.path));
  st.SetBytesProcessed(st.iterations() * volume_bytes(v));
}
BENCHMARK(BM_ReadNrrd_512)->ArgNames({"f32", "gzip"})->Args({0, 0})->Args({1, 0})->Args({0, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

// The anisotropic chamfer mask (scalar passes + verification) on the same ball.
static void BM_AnisotropicChamfer_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const Mask& m = bench::ball256();
  const ChamferWeights w = ChamferWeights::for_spacing({0.957, 0.957, 1.5});
  for (auto _ : st) benchmark::DoNotOptimize(chamfer_field(m, w));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_AnisotropicChamfer_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

namespace {
// A million-node tree: random walk positions in a 512^3 grid, radii and a random parent < id.
const SkeletonTree& million() {
  static const SkeletonTree t = [] {
    SkeletonTree s;
    s.grid.dims = {512, 512, 512};
    s.grid.spacing = {0.7, 0.7, 1.2};
    std::mt19937 rng(1);
    std::uniform_int_distribution<int> c(0, 511), d(3, 60);
    s.nodes.resize(1000000);
    for (std::size_t i = 0; i < s.nodes.size(); ++i) {
      TreeNode& n = s.nodes[i];
      n.voxel = {c(rng), c(rng), c(rng)};
      n.position = Vec3(n.voxel[0], n.voxel[1], n.voxel[2]);
      n.dt = d(rng);
      n.cmb = (i % 3) == 0;
      n.parent = i == 0 ? -1 : int(std::uniform_int_distribution<std::size_t>(0, i - 1)(rng));
    }
    s.roots = {0};
    return s;
  }();
  return t;
}
}  // namespace

static void BM_TreeFile_Write_1M(benchmark::State& st) {
  const fs::path p = fs::temp_directory_path() / "voxrig_bench_1m.json";
  for (auto _ : st) write_tree(p, million());
  const auto bytes = fs::file_size(p);
  st.SetBytesProcessed(st.iterations() * int64_t(bytes));
  st.counters["MB"] = double(bytes) / 1e6;
}
BENCHMARK(BM_TreeFile_Write_1M)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

static void BM_TreeFile_Read_1M(benchmark::State& st) {
  const fs::path p = fs::temp_directory_path() / "voxrig_bench_1m.json";
  if (!fs::exists(p)) write_tree(p, million());
  for (auto _ : st) benchmark::DoNotOptimize(read_tree(p));
  st.SetBytesProcessed(st.iterations() * int64_t(fs::file_size(p)));
}
BENCHMARK(BM_TreeFile_Read_1M)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// The skull: lossless skeleton, exact tree and regrowth on both metrics, 2 cores, from memory
// (reading the 14 MB raw scan adds ~15 ms). Uses Debian's head CT when setup.sh --test fetched it.
static void skull_pipeline(benchmark::State& st, MetricKind metric) {
  static const Mask mask = [] {
    const fs::path ct = fs::path(VOXRIG_SOURCE_DIR) / "tests/data/debian/cranium/matrix.dat";
    if (!fs::exists(ct)) return bench::skull_like();
    RawLayout L;
    L.dims = {256, 256, 108};
    L.type = VoxelType::i16;
    L.spacing = {0.9570312, 0.9570312, 1.5};
    const auto v = std::get<Grid<std::int16_t>>(read_raw(ct, L));
    Mask m(v.geometry());
    for (std::size_t i = 0; i < v.size(); ++i) m.data()[i] = v.data()[i] >= 226;
    return m;
  }();
  std::size_t nodes = 0;
  bench::reset_peak_memory();
  for (auto _ : st) {
    const Skeleton s = extract_skeleton(mask, {.lossless = true, .metric = metric});
    const SkeletonTree t = build_skeleton_tree(s);
    benchmark::DoNotOptimize(reconstruct(t));
    nodes = t.nodes.size();
  }
  st.counters["nodes"] = double(nodes);
  st.counters["peak_MiB"] = bench::peak_memory_mib();
  st.SetItemsProcessed(st.iterations() * int64_t(mask.size()));
}
static void BM_Skull_Lossless_Chamfer(benchmark::State& st) { skull_pipeline(st, MetricKind::chamfer); }
static void BM_Skull_Lossless_Euclidean(benchmark::State& st) { skull_pipeline(st, MetricKind::euclidean); }
BENCHMARK(BM_Skull_Lossless_Chamfer)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_Skull_Lossless_Euclidean)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// 1024^3: the insect scaled 8x (70 million object voxels): chamfer DT, skeleton at TP 2.0, tree
// and one regrown frame, with the peak resident memory of the whole run (mask included).
static void BM_Insect1024_Pipeline(benchmark::State& st) {
  bench::reset_peak_memory();
  const Mask big = bench::scaled_insect(8);
  std::size_t nodes = 0;
  for (auto _ : st) {
    const SkeletonTree t = build_skeleton_tree(extract_skeleton(big, {.thinness = 2.0}));
    benchmark::DoNotOptimize(reconstruct(t));
    nodes = t.nodes.size();
  }
  st.counters["nodes"] = double(nodes);
  st.counters["peak_MiB"] = bench::peak_memory_mib();
}
BENCHMARK(BM_Insect1024_Pipeline)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
