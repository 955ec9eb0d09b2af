// The VDB reader against files OpenVDB writes in every layout it has (compression, half floats,
// tiles, several grids), and against the same files with one field made hostile: each is refused
// in one line before OpenVDB reads it, and random damage never crashes.
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>

#include <filesystem>
#include <fstream>
#include <cstring>
#include <iterator>
#include <random>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/io/volume_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

class VdbWalk : public ::testing::Test {
 protected:
  void SetUp() override { openvdb::initialize(); }
  const fixtures::TempDir tmp{"vdb"};
  const fs::path& dir = tmp.path();
};

// A grid with leaves of mixed values, an inactive-but-non-background region and a constant
// tile: every flag byte of the node coding appears somewhere.
openvdb::FloatGrid::Ptr sample_grid(const std::string& name, float scale = 1.0f) {
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName(name);
  g->setTransform(openvdb::math::Transform::createLinearTransform(0.5));
  auto acc = g->getAccessor();
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 13; ++j)
      for (int i = 0; i < 30; ++i)
        if ((i + 2 * j + 3 * k) % 7 != 0) acc.setValue(openvdb::Coord(i, j, k), scale * float(1 + (i * j + k) % 9));
  acc.setValueOff(openvdb::Coord(3, 3, 3), -2.0f);
  g->tree().addTile(1, openvdb::Coord(128, 0, 0), scale * 4.0f, true);     // a 128^3 tile in a node
  g->tree().addTile(3, openvdb::Coord(8192, 0, 0), scale * 5.0f, false);  // an inactive root tile
  return g;
}

void write(const fs::path& p, const openvdb::GridPtrVec& grids, std::uint32_t compression) {
  openvdb::io::File f(p.string());
  f.setCompression(compression);
  f.write(grids);
  f.close();
}

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void put(const fs::path& p, const std::string& b) { std::ofstream(p, std::ios::binary) << b; }

// The reference: OpenVDB's own reading of its file, sampled on voxrig's box.
void expect_same_voxels(const fs::path& p, const std::string& name) {
  openvdb::io::File f(p.string());
  f.open(false);
  auto ref = openvdb::gridPtrCast<openvdb::FloatGrid>(f.readGrid(name));
  f.close();
  const AnyGrid got = read_volume(p);
  const auto& v = std::get<Grid<float>>(got);
  const openvdb::CoordBBox box = ref->evalActiveVoxelBoundingBox();
  ASSERT_EQ(v.dims()[0], box.dim().x());
  auto acc = ref->getConstAccessor();
  std::size_t checked = 0;
  for (int k = 0; k < v.dims()[2]; k += 3)
    for (int j = 0; j < v.dims()[1]; j += 2)
      for (int i = 0; i < v.dims()[0]; ++i, ++checked)
        ASSERT_EQ(v(i, j, k), acc.getValue(box.min().offsetBy(i, j, k))) << i << "," << j << "," << k;
  EXPECT_GT(checked, 1000u);
}

void expect_refused(const fs::path& p, const std::string& fragment) {
  try {
    read_volume(p);
    ADD_FAILURE() << p << " was read";
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
  }
}

std::size_t find(const std::string& b, const std::string& what) {
  const auto at = b.find(what);
  EXPECT_NE(at, std::string::npos) << what;
  return at;
}
template <class T>
void poke(std::string& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);
}

}  // namespace

TEST_F(VdbWalk, EveryCompressionOpenVdbWritesIsReadVoxelForVoxel) {
  using namespace openvdb::io;
  for (std::uint32_t c : std::initializer_list<std::uint32_t>{COMPRESS_NONE, COMPRESS_ZIP, COMPRESS_ACTIVE_MASK, COMPRESS_ZIP | COMPRESS_ACTIVE_MASK,
                          COMPRESS_BLOSC, COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK}) {
    SCOPED_TRACE(c);
    const fs::path p = dir / ("c" + std::to_string(c) + ".vdb");
    write(p, {sample_grid("density")}, c);
    expect_same_voxels(p, "density");
  }
}

TEST_F(VdbWalk, HalfFloatGridsAreRead) {
  using namespace openvdb::io;
  for (std::uint32_t c : std::initializer_list<std::uint32_t>{COMPRESS_NONE, COMPRESS_ZIP | COMPRESS_ACTIVE_MASK, COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK}) {
    auto g = sample_grid("density");
    g->setSaveFloatAsHalf(true);
    const fs::path p = dir / ("h" + std::to_string(c) + ".vdb");
    write(p, {g}, c);
    expect_same_voxels(p, "density");
  }
}

// The delayed-load metadata of a grid with few leaves holds arrays under 128 bytes, which
// OpenVDB's blosc pads to 128 (a file pyopenvdb wrote was refused before this was known).
TEST_F(VdbWalk, DelayedLoadArraysPaddedTo128BytesAreRead) {
  for (int leaves : {1, 6, 10, 16, 17}) {
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    for (int n = 0; n < leaves; ++n) g->tree().setValue(openvdb::Coord(8 * n, 0, 0), float(n + 1));
    const fs::path p = dir / ("l" + std::to_string(leaves) + ".vdb");
    write(p, {g}, openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
    const auto v = std::get<Grid<float>>(read_volume(p));
    EXPECT_EQ(v.dims()[0], 8 * (leaves - 1) + 1) << leaves;
    EXPECT_EQ(v(8 * (leaves - 1), 0, 0), float(leaves));
  }
}

TEST_F(VdbWalk, TheDensityGridIsChosenAmongOthersAndOnlyItIsRead) {
  auto vel = openvdb::Vec3SGrid::create();
  vel->setName("density");  // a vector grid of that name comes first: it is not readable
  vel->tree().setValue(openvdb::Coord(1, 1, 1), openvdb::Vec3s(1, 2, 3));
  auto b = openvdb::BoolGrid::create(false);
  b->setName("mask");
  b->tree().setValue(openvdb::Coord(2, 2, 2), true);
  const fs::path p = dir / "multi.vdb";
  write(p, {vel, b, sample_grid("temperature", 2.0f)}, openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
  expect_same_voxels(p, "temperature");
  // A float density after a float temperature: density wins.
  const fs::path q = dir / "two.vdb";
  write(q, {sample_grid("temperature", 2.0f), sample_grid("density", 3.0f)}, openvdb::io::COMPRESS_ZIP);
  expect_same_voxels(q, "density");
  // A damaged grid that voxrig does not read does not stop it reading the one it does.
  std::string bytes = bytes_of(p);
  const auto vel_tree = find(bytes, "vec3s");  // a byte inside the vector grid's metadata region
  bytes[vel_tree + 200] ^= 0x55;
  put(p, bytes);
  expect_same_voxels(p, "temperature");
}

TEST_F(VdbWalk, OpenVdbMetadataSizedFromTheFileIsRefusedBeforeAllocating) {
  // The fuzz finding: a string metadata value claiming 369 MB in a file of a few KB.
  const fs::path p = dir / "meta.vdb";
  auto g = sample_grid("density");
  g->insertMeta("note", openvdb::StringMetadata("hello"));
  write(p, {g}, openvdb::io::COMPRESS_BLOSC);
  std::string b = bytes_of(p);
  const auto at = find(b, "hello") - 4;
  poke<std::uint32_t>(b, at, 0x7fffffff);
  put(p, b);
  expect_refused(p, "metadata 'note' of type 'string' claims 2147483647 bytes");
  // A name length past the end of the file.
  b = bytes_of(dir / "meta.vdb");
  write(p, {g}, openvdb::io::COMPRESS_BLOSC);
  b = bytes_of(p);
  poke<std::uint32_t>(b, find(b, "note") - 4, 0xfffffff0u);
  put(p, b);
  expect_refused(p, "a metadata name claims 4294967280 characters");
}

TEST_F(VdbWalk, RootCountsTileFlagsAndBlockSizesFromTheFileAreChecked) {
  const fs::path good = dir / "good.vdb";
  write(good, {sample_grid("density")}, openvdb::io::COMPRESS_ZIP);
  const std::string base = bytes_of(good);
  // Root counts follow the transform: "UniformScaleMap" (its 120 bytes), the buffer count and
  // the background.
  const auto counts = find(base, "UniformScaleMap") + 15 + 120 + 4 + 4;
  std::uint32_t tiles = 0, children = 0;
  std::memcpy(&tiles, base.data() + counts, 4);
  std::memcpy(&children, base.data() + counts + 4, 4);
  ASSERT_EQ(tiles, 1u);  // the inactive 4096^3 tile
  ASSERT_GE(children, 1u);
  const fs::path p = dir / "bad.vdb";
  std::string b = base;
  poke<std::uint32_t>(b, counts, 0xffffffffu);  // OpenVDB looped 4e9 times past the end
  put(p, b);
  expect_refused(p, "4294967295 root tiles");
  b = base;
  poke<std::uint32_t>(b, counts + 4, 16777217u);  // and allocated a 256 KB node each time
  put(p, b);
  expect_refused(p, "16777217 root children");
  // The tile's active flag, read by OpenVDB into a bool.
  b = base;
  b[counts + 8 + 12 + 4] = 2;
  put(p, b);
  expect_refused(p, "active flag is 2, not 0 or 1");
  // A tile off the 4096-voxel root grid.
  b = base;
  poke<std::int32_t>(b, counts + 8, 17);
  put(p, b);
  expect_refused(p, "not on the 4096-voxel grid");
}

// Found by fuzzing: a scale of 0 in the file's transform made OpenVDB throw ArithmeticError
// from getAffineMap, outside the reader's error handling: std::terminate.
TEST_F(VdbWalk, ASingularTransformIsAnErrorOfTheFileNotAnAbort) {
  write(dir / "good.vdb", {sample_grid("density")}, openvdb::io::COMPRESS_BLOSC);
  std::string b = bytes_of(dir / "good.vdb");
  const auto scale = find(b, "UniformScaleMap") + 15;
  for (int i = 0; i < 3; ++i) poke<double>(b, scale + 8 * std::size_t(i), 0.0);
  put(dir / "singular.vdb", b);
  expect_refused(dir / "singular.vdb", "not a readable VDB file");
}

TEST_F(VdbWalk, AnUncompressedBlockLongerThanItsNodeIsRefused) {
  // OpenVDB reads an uncompressed block of the length the file gives into the node's buffer,
  // and checks the length only afterwards: a longer one would overrun the buffer.
  const fs::path good = dir / "good.vdb";
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  std::mt19937 rng(3);  // random bits (finite floats): zip cannot shrink them
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        const std::uint32_t bits = rng() & 0xbf7fffffu;
        float v;
        std::memcpy(&v, &bits, 4);
        g->tree().setValue(openvdb::Coord(i, j, k), v);
      }
  write(good, {g}, openvdb::io::COMPRESS_ZIP);
  std::string b = bytes_of(good);
  // Zip stores a block it cannot shrink uncompressed, as minus its length: the leaf's -2048.
  std::string minus(8, '\0');
  poke<std::int64_t>(minus, 0, -2048);
  const auto at = b.rfind(minus);
  ASSERT_NE(at, std::string::npos);
  poke<std::int64_t>(b, at, -4096);
  put(dir / "bad.vdb", b);
  expect_refused(dir / "bad.vdb", "an uncompressed block of 4096 bytes where 2048 belong");
}

TEST_F(VdbWalk, OldFormatsStreamsAndNewerVersionsAreNamed) {
  const fs::path good = dir / "good.vdb";
  write(good, {sample_grid("density")}, openvdb::io::COMPRESS_BLOSC);
  std::string b = bytes_of(good);
  poke<std::uint32_t>(b, 8, 221);
  put(dir / "old.vdb", b);
  expect_refused(dir / "old.vdb", "format version 221 predates OpenVDB 2.0");
  poke<std::uint32_t>(b, 8, 300);
  put(dir / "new.vdb", b);
  expect_refused(dir / "new.vdb", "format version 300 is newer");
  b = bytes_of(good);
  b[20] = 0;
  put(dir / "stream.vdb", b);
  expect_refused(dir / "stream.vdb", "without grid offsets");
}

// Seeded damage: every byte flip, truncation and overwrite of a valid file is either read or
// refused with voxrig's error; none may crash or hang (run under the sanitizers in CI).
TEST_F(VdbWalk, RandomDamageIsReadOrRefusedNeverACrash) {
  using namespace openvdb::io;
  // Damage can make a tile active and the volume huge: legitimate, but refused by a small budget.
  set_memory_budget(std::uint64_t(256) << 20);
  std::mt19937 rng(11);
  for (std::uint32_t c : std::initializer_list<std::uint32_t>{COMPRESS_ZIP | COMPRESS_ACTIVE_MASK, COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK, COMPRESS_NONE}) {
    const fs::path good = dir / "good.vdb";
    auto g = sample_grid("density");
    g->setSaveFloatAsHalf(c == COMPRESS_NONE);
    write(good, {g}, c);
    const std::string base = bytes_of(good);
    int refused = 0, read = 0;
    for (int t = 0; t < 150; ++t) {
      std::string b = base;
      const int kind = t % 3;
      std::uniform_int_distribution<std::size_t> pos(0, b.size() - 1);
      if (kind == 0) {
        for (int n = 0; n < 4; ++n) b[pos(rng)] ^= char(1 << (rng() % 8));
      } else if (kind == 1) {
        b.resize(pos(rng));
      } else {
        const auto at = pos(rng);
        for (std::size_t i = at; i < std::min(b.size(), at + 4); ++i) b[i] = char(0xff);
      }
      put(dir / "damaged.vdb", b);
      try {
        read_volume(dir / "damaged.vdb");
        ++read;
      } catch (const Error&) {
        ++refused;
      }
    }
    EXPECT_GT(refused, 50) << c;  // most damage is caught
    EXPECT_EQ(read + refused, 150);
  }
  set_memory_budget(0);
}

// Found by the damage test above: the box of a damaged tile was allocated and filled before the
// geometry's 4e9-voxel limit refused it (22 GB and 78 s on this machine).
TEST_F(VdbWalk, AGridOfMoreThan4e9VoxelsIsRefusedBeforeItIsAllocated) {
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  g->tree().addTile(3, openvdb::Coord(0, 0, 0), 1.0f, true);  // 4096^3 active voxels
  write(dir / "huge.vdb", {g}, openvdb::io::COMPRESS_BLOSC);
  set_memory_budget(std::uint64_t(1) << 50);  // not the budget: the limit on grid size
  EXPECT_THROW(read_volume(dir / "huge.vdb"), InvalidData);
  set_memory_budget(0);
}
