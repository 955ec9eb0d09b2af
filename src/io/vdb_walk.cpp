// The layout walk of an OpenVDB file (see vdb_walk.hpp for what it checks and why).
#include "vdb_walk.hpp"

#include <openvdb/openvdb.h>
#include <openvdb/io/Compression.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <tuple>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"

namespace fs = std::filesystem;

namespace voxrig::detail {

namespace {

using Internal5 = openvdb::FloatTree::RootNodeType::ChildNodeType;
using Internal4 = Internal5::ChildNodeType;
using Leaf = openvdb::FloatTree::LeafNodeType;
static_assert(Internal5::LOG2DIM == 5 && Internal4::LOG2DIM == 4 && Leaf::LOG2DIM == 3);

constexpr std::uint32_t kOldestVersion = openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION;  // 222
constexpr std::uint32_t kInstancing = openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING;         // 216
constexpr std::uint64_t kLeafMaskBytes = Leaf::NUM_VALUES / 8;                                  // 64

// Byte reader over the file with bounds checks: every failure names the field and its offset.
class Reader {
 public:
  explicit Reader(const fs::path& path) : p_(path.string()), f_(path, std::ios::binary) {
    std::error_code ec;
    size_ = fs::file_size(path, ec);
    if (!f_ || ec) throw IoError("cannot read '" + p_ + "'");
  }

  [[noreturn]] void refuse(const std::string& what) const {
    throw InvalidData("'" + p_ + "': not a readable VDB file: " + what);
  }
  [[noreturn]] void refuse_at(std::uint64_t at, const std::string& what) const {
    refuse(what + " (at byte " + std::to_string(at) + ")");
  }

  std::uint64_t pos() const { return pos_; }
  std::uint64_t size() const { return size_; }
  std::uint64_t left() const { return size_ - pos_; }

  void need(std::uint64_t n, const char* what) const {
    if (n > left())
      refuse_at(pos_, std::string(what) + " needs " + std::to_string(n) + " bytes, but the file ends " +
                          std::to_string(left()) + " bytes later");
  }
  void bytes(void* out, std::uint64_t n, const char* what) {
    need(n, what);
    if (!f_.read(static_cast<char*>(out), std::streamsize(n))) refuse_at(pos_, std::string("cannot read ") + what);
    pos_ += n;
  }
  template <class T>
  T get(const char* what) {
    T v{};
    bytes(&v, sizeof v, what);
    return v;
  }
  void skip(std::uint64_t n, const char* what) {
    need(n, what);
    pos_ += n;
    // A short skip stays inside the stream's buffer (a seek would drop it: one read a leaf).
    if (n <= 65536) f_.ignore(std::streamsize(n));
    else f_.seekg(std::streamoff(pos_));
  }
  void seek(std::uint64_t at) {
    pos_ = at;
    f_.clear();
    f_.seekg(std::streamoff(pos_));
  }
  // io::readString: a 32-bit length, then the characters.
  std::string string(const char* what) {
    const auto at = pos_;
    const auto n = get<std::uint32_t>(what);
    if (n > left())
      refuse_at(at, std::string(what) + " claims " + std::to_string(n) + " characters, but the file has " +
                        std::to_string(left()) + " bytes left");
    std::string s(n, '\0');
    if (n) bytes(s.data(), n, what);
    return s;
  }

 private:
  std::string p_;
  std::ifstream f_;
  std::uint64_t size_ = 0, pos_ = 0;
};

// A blosc block's 16-byte header: bytes 4..7 the uncompressed size, 12..15 the compressed size.
// OpenVDB's point-stream blosc (the delayed-load metadata) pads arrays under 128 bytes to 128.
void check_blosc_header(Reader& r, std::uint64_t block_bytes, std::uint64_t expect, const char* what,
                        bool padded_to_128 = false) {
  const auto at = r.pos();
  if (block_bytes < 16) r.refuse_at(at, std::string(what) + ": a blosc block of " + std::to_string(block_bytes) + " bytes (its header alone is 16)");
  unsigned char h[16];
  r.bytes(h, sizeof h, what);
  std::uint32_t nbytes, cbytes;
  std::memcpy(&nbytes, h + 4, 4);
  std::memcpy(&cbytes, h + 12, 4);
  if (nbytes != expect && !(padded_to_128 && nbytes == 128 && expect <= 128))
    r.refuse_at(at, std::string(what) + ": a blosc block that unpacks to " + std::to_string(nbytes) + " bytes where " +
                        std::to_string(expect) + " belong");
  if (cbytes != block_bytes)
    r.refuse_at(at, std::string(what) + ": a blosc block whose header says " + std::to_string(cbytes) +
                        " bytes where the file gives " + std::to_string(block_bytes));
  r.skip(block_bytes - 16, what);
}

// io::readData: one block of `expect` bytes, blosc, zip or raw, as the grid's flags say.
void walk_block(Reader& r, std::uint32_t compression, std::uint64_t expect, const char* what) {
  if (!(compression & (openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ZIP))) return r.skip(expect, what);
  const auto at = r.pos();
  const auto n = r.get<std::int64_t>(what);
  if (n <= 0) {
    // Stored uncompressed: OpenVDB reads -n bytes into a buffer of `expect` bytes.
    if (n == std::numeric_limits<std::int64_t>::min() || std::uint64_t(-n) != expect)
      r.refuse_at(at, std::string(what) + ": an uncompressed block of " + (n == std::numeric_limits<std::int64_t>::min() ? std::string("-2^63") : std::to_string(-n)) +
                          " bytes where " + std::to_string(expect) + " belong");
    return r.skip(expect, what);
  }
  if (std::uint64_t(n) > r.left())
    r.refuse_at(at, std::string(what) + ": a compressed block of " + std::to_string(n) + " bytes, but the file has " +
                        std::to_string(r.left()) + " bytes left");
  if (compression & openvdb::io::COMPRESS_BLOSC) return check_blosc_header(r, std::uint64_t(n), expect, what);
  r.skip(std::uint64_t(n), what);  // zlib never writes past the size it is given
}

// io::readCompressedValues for a node of `count` values, `active` of them on in its value mask.
void walk_values(Reader& r, std::uint32_t compression, bool half, std::uint64_t count, std::uint64_t active,
                 const char* what) {
  // The flag byte: NO_MASK_OR_INACTIVE_VALS 0 ... NO_MASK_AND_ALL_VALS 6.
  const auto flag = r.get<std::int8_t>(what);
  if (flag == 2 || flag == 4 || flag == 5) r.skip(sizeof(float), what);  // one inactive value
  if (flag == 5) r.skip(sizeof(float), what);                             // a second one
  if (flag == 3 || flag == 4 || flag == 5) r.skip(count / 8, what);       // the selection mask
  const bool only_active = (compression & openvdb::io::COMPRESS_ACTIVE_MASK) && flag != 6;
  const std::uint64_t stored = only_active ? active : count;
  if (half && stored == 0) return;  // HalfReader writes and reads no block for no values
  walk_block(r, compression, stored * (half ? 2 : sizeof(float)), what);
}

// A name from the file, fit for a one-line message: at most 40 characters, others escaped.
std::string shown(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size() && i < 40; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(char(c));
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  if (s.size() > 40) out += "...";
  return out;
}

std::uint64_t popcount(const std::vector<std::uint64_t>& words) {
  std::uint64_t n = 0;
  for (auto w : words) n += std::uint64_t(std::popcount(w));
  return n;
}

// MetaMap::readMeta: a count, then name, type name, a 32-bit size and the value, each.
void walk_metadata(Reader& r, const char* what) {
  const auto at = r.pos();
  const auto count = r.get<std::uint32_t>(what);
  if (std::uint64_t(count) * 12 > r.left())
    r.refuse_at(at, std::string(what) + ": " + std::to_string(count) + " entries cannot fit the " + std::to_string(r.left()) +
                        " bytes left");
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::string name = r.string("a metadata name");
    const std::string type = r.string("a metadata type");
    const auto value_at = r.pos();
    const auto size = r.get<std::uint32_t>("a metadata size");
    const std::string field = "metadata '" + shown(name) + "' of type '" + shown(type) + "'";
    if (type == "__delayedload") {
      // DelayedLoadMetadata: a leaf count, then a flag byte a leaf and a compressed size a leaf,
      // each blosc-packed or raw. OpenVDB sizes both arrays from the count before it checks them.
      if (size == 0) continue;
      const auto count_at = r.pos();
      const auto leaves = r.get<std::uint32_t>("delayed-load metadata");
      if (std::uint64_t(leaves) * kLeafMaskBytes > r.size())
        r.refuse_at(count_at, field + " counts " + std::to_string(leaves) + " leaves, more than a file of " +
                                  std::to_string(r.size()) + " bytes can hold");
      // One array of `n` bytes: blosc-packed when its byte count is not 0, else raw. Returns the
      // bytes it took.
      auto array = [&](std::uint32_t packed, std::uint64_t n, const char* name) -> std::uint64_t {
        if (packed == 0) {
          r.skip(n, name);
          return n;
        }
        if (packed > r.left()) r.refuse_at(r.pos(), field + " runs past the end of the file");
        check_blosc_header(r, packed, n, name, true);
        return packed;
      };
      std::uint64_t total = 12;
      total += array(r.get<std::uint32_t>("delayed-load metadata"), leaves, "delayed-load masks");
      const auto size_bytes = r.get<std::uint32_t>("delayed-load metadata");
      if (size_bytes != std::numeric_limits<std::uint32_t>::max())  // the sizes are optional
        total += array(size_bytes, std::uint64_t(leaves) * 8, "delayed-load block sizes");
      if (total < size) r.skip(size - total, "delayed-load metadata");
      continue;
    }
    if (type != "string" && openvdb::Metadata::isRegisteredType(type)) {
      // A fixed-size value: OpenVDB reads its own size, whatever the size field says.
      if (type == "bool") {
        const auto b = r.get<unsigned char>("a bool metadata value");
        if (b > 1) r.refuse_at(value_at + 4, field + " holds " + std::to_string(b) + ", not 0 or 1");
        continue;
      }
      r.skip(openvdb::Metadata::createMetadata(type)->size(), "a metadata value");
      continue;
    }
    // A string, or a type OpenVDB does not know (kept as that many raw bytes).
    if (size > r.left())
      r.refuse_at(value_at, field + " claims " + std::to_string(size) + " bytes, but the file has " +
                                std::to_string(r.left()) + " bytes left");
    r.skip(size, "a metadata value");
  }
}

// Transform::read: a map type name, then that map's numbers (math/Maps.h).
void walk_transform(Reader& r) {
  const auto at = r.pos();
  const std::string type = r.string("the transform's map type");
  std::uint64_t bytes = 0;
  if (type == "AffineMap" || type == "UnitaryMap") bytes = 16 * 8;
  else if (type == "ScaleMap" || type == "UniformScaleMap") bytes = 5 * 24;
  else if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap") bytes = 6 * 24;
  else if (type == "TranslationMap") bytes = 24;
  else if (type == "NonlinearFrustumMap") r.refuse_at(at, "the grid's transform is a frustum, not linear");
  else r.refuse_at(at, "unknown transform map type '" + shown(type) + "'");
  r.skip(bytes, "the transform");
}

struct Walk {
  Reader& r;
  std::uint32_t compression = 0;
  bool half = false;
  // Active voxels a leaf, from its topology mask: OpenVDB sizes the leaf's stored values by it.
  std::vector<std::uint16_t> leaf_active;
  std::uint64_t internal5 = 0, internal4 = 0;

  std::vector<std::uint64_t> mask(std::uint64_t bits, const char* what) {
    std::vector<std::uint64_t> m(bits / 64);
    r.bytes(m.data(), bits / 8, what);
    return m;
  }

  template <class F>
  static void each_on(const std::vector<std::uint64_t>& m, F&& f) {
    for (std::size_t w = 0; w < m.size(); ++w)
      for (auto bits = m[w]; bits; bits &= bits - 1) f(w * 64 + std::size_t(std::countr_zero(bits)));
  }

  // InternalNode::readTopology: child mask, value mask, the node's values, then each child.
  void internal_topology(int log2dim) {
    const std::uint64_t n = std::uint64_t(1) << (3 * log2dim);
    const auto children = mask(n, "an internal node's child mask");
    const auto values = mask(n, "an internal node's value mask");
    walk_values(r, compression, half, n, popcount(values), "an internal node's values");
    if (log2dim == 5) ++internal5; else ++internal4;
    const std::uint64_t kids = popcount(children);
    // Each child reads at least its masks; OpenVDB allocates it before it reads them.
    const std::uint64_t least = log2dim == 5 ? 2 * 4096 / 8 : kLeafMaskBytes;
    if (kids * least > r.left())
      r.refuse_at(r.pos(), "an internal node with " + std::to_string(kids) + " children that cannot fit the " +
                               std::to_string(r.left()) + " bytes left");
    each_on(children, [&](std::size_t) {
      if (log2dim == 5) return internal_topology(4);
      std::array<std::uint64_t, kLeafMaskBytes / 8> m;
      r.bytes(m.data(), kLeafMaskBytes, "a leaf's value mask");
      unsigned on = 0;
      for (auto word : m) on += unsigned(std::popcount(word));
      leaf_active.push_back(std::uint16_t(on));
    });
  }

  // The buffers, in the order the topology gave: per leaf its value mask again, then its values.
  // OpenVDB counts the stored values with one of the two masks (which one depends on the stream),
  // so both must count the same.
  void buffers(std::size_t& leaf) {
    std::array<std::uint64_t, kLeafMaskBytes / 8> m;
    const auto at = r.pos();
    r.bytes(m.data(), kLeafMaskBytes, "a leaf's value mask");
    unsigned on = 0;
    for (auto word : m) on += unsigned(std::popcount(word));
    if (leaf >= leaf_active.size() || on != leaf_active[leaf])
      r.refuse_at(at, "a leaf's value mask counts other voxels than the one in the tree's topology");
    walk_values(r, compression, half, Leaf::NUM_VALUES, on, "a leaf's voxel values");
    ++leaf;
  }
};

struct Descriptor {
  std::string name, type;
  bool instance = false, half = false;
  std::uint64_t grid_pos = 0, end_pos = 0;
};

}  // namespace

namespace {

// Archive::readHeader: the magic number, a version OpenVDB reads, grid offsets, the file's
// metadata. Returns the format version.
std::uint32_t walk_header(Reader& r, const fs::path& path) {
  if (r.size() < 8 || r.get<std::int64_t>("the magic number") != openvdb::OPENVDB_MAGIC)
    throw InvalidData("'" + path.string() + "': not a readable VDB file (no VDB magic number)");
  const auto version = r.get<std::uint32_t>("the format version");
  if (version < kOldestVersion)
    r.refuse("format version " + std::to_string(version) + " predates OpenVDB 2.0; voxrig reads versions " +
             std::to_string(kOldestVersion) + " to " + std::to_string(openvdb::OPENVDB_FILE_VERSION));
  if (version > openvdb::OPENVDB_FILE_VERSION)
    r.refuse("format version " + std::to_string(version) + " is newer than this OpenVDB reads (" +
             std::to_string(openvdb::OPENVDB_FILE_VERSION) + ")");
  r.skip(8, "the library version");
  if (!r.get<char>("the grid-offsets flag"))
    r.refuse("written as a stream without grid offsets (write it with a File, as Blender and Houdini do)");
  r.skip(36, "the file's UUID");
  walk_metadata(r, "the file's metadata");
  return version;
}

// File::readGridDescriptors: each descriptor, then a jump to the end of its grid.
std::vector<Descriptor> walk_descriptors(Reader& r, std::uint32_t version) {
  const auto count_at = r.pos();
  const auto count = r.get<std::int32_t>("the grid count");
  if (count < 0 || std::uint64_t(count) * 36 > r.left())
    r.refuse_at(count_at, "a grid count of " + std::to_string(count) + " in the " + std::to_string(r.left()) + " bytes left");
  std::vector<Descriptor> grids;
  for (std::int32_t i = 0; i < count; ++i) {
    const auto at = r.pos();
    Descriptor d;
    const std::string unique = r.string("a grid's name");
    d.name = unique.substr(0, unique.find('\x1e'));  // GridDescriptor::stripSuffix
    d.type = r.string("a grid's type");
    const std::string half_suffix = "_HalfFloat";
    if (d.type.size() > half_suffix.size() && d.type.ends_with(half_suffix))
      d.half = true, d.type.resize(d.type.size() - half_suffix.size());
    if (version >= kInstancing) d.instance = !r.string("a grid's instance parent").empty();
    if (!openvdb::GridBase::isRegistered(d.type)) r.refuse_at(at, "a grid of unknown type '" + shown(d.type) + "'");
    const auto gp = r.get<std::int64_t>("a grid's offset"), bp = r.get<std::int64_t>("a grid's block offset"),
               ep = r.get<std::int64_t>("a grid's end offset");
    const auto here = std::int64_t(r.pos());
    if (gp < here || bp < gp || ep < bp || std::uint64_t(ep) > r.size())
      r.refuse_at(at, "grid offsets " + std::to_string(gp) + ", " + std::to_string(bp) + ", " + std::to_string(ep) +
                          " out of order or past the end of the file (" + std::to_string(r.size()) + " bytes)");
    d.grid_pos = std::uint64_t(gp), d.end_pos = std::uint64_t(ep);
    grids.push_back(d);
    r.seek(d.end_pos);
  }
  return grids;
}

// The grid voxrig reads: "density" if readable, else the first readable float grid, found by name
// the way File::readGrid(name) finds it (the first descriptor of that name), so the grid walked
// is the grid OpenVDB reads.
const Descriptor& target_grid(const std::vector<Descriptor>& grids, const fs::path& path) {
  auto first_named = [&](const std::string& name) {
    return std::find_if(grids.begin(), grids.end(), [&](const Descriptor& d) { return d.name == name; });
  };
  auto readable = [&](const Descriptor& d) {
    return d.type == openvdb::FloatGrid::gridType() && !d.instance && d.name.find('[') == std::string::npos &&
           &*first_named(d.name) == &d;
  };
  const Descriptor* target = nullptr;
  for (const auto& d : grids)
    if (d.name == "density" && readable(d)) target = &d;
  for (const auto& d : grids)
    if (!target && readable(d)) target = &d;
  if (!target) throw InvalidData("'" + path.string() + "': holds no float grid");
  return *target;
}

// The root's tiles and children: keys aligned to the 4096-voxel child size, in range, unique, in
// OpenVDB's order; each child's internal topology walked.
void walk_root(Reader& r, Walk& w, std::uint32_t tiles, std::uint32_t children) {
  using Key = std::tuple<std::int32_t, std::int32_t, std::int32_t>;
  std::set<Key> tile_keys;
  auto key = [&](const char* what) {
    const auto at = r.pos();
    std::int32_t v[3];
    r.bytes(v, sizeof v, what);
    for (auto c : v)
      if ((c & 4095) != 0 || c > std::numeric_limits<std::int32_t>::max() - 4095)
        r.refuse_at(at, std::string(what) + " at " + std::to_string(v[0]) + "," + std::to_string(v[1]) + "," +
                            std::to_string(v[2]) + " is not on the 4096-voxel grid of root keys");
    return std::pair{Key{v[0], v[1], v[2]}, at};
  };
  std::optional<Key> last;
  for (std::uint32_t i = 0; i < tiles; ++i) {
    const auto [k, at] = key("a root tile");
    if (last && !(*last < k)) r.refuse_at(at, "root tiles out of order or repeated");
    last = k;
    tile_keys.insert(k);
    r.skip(sizeof(float), "a root tile's value");
    const auto active = r.get<unsigned char>("a root tile's active flag");
    if (active > 1) r.refuse_at(r.pos() - 1, "a root tile's active flag is " + std::to_string(active) + ", not 0 or 1");
  }
  last.reset();
  for (std::uint32_t i = 0; i < children; ++i) {
    const auto [k, at] = key("a root child");
    if ((last && !(*last < k)) || tile_keys.count(k)) r.refuse_at(at, "root children out of order, repeated or on a tile");
    last = k;
    w.internal_topology(5);
  }
}

}  // namespace

VdbGridPlan walk_vdb(const fs::path& path) {
  Reader r(path);
  const std::uint32_t version = walk_header(r, path);

  const std::vector<Descriptor> grids = walk_descriptors(r, version);

  const Descriptor* target = &target_grid(grids, path);

  // Archive::readGrid for that grid.
  r.seek(target->grid_pos);
  Walk w{r};
  w.half = target->half;
  w.compression = r.get<std::uint32_t>("the grid's compression flags");
  walk_metadata(r, "the grid's metadata");
  walk_transform(r);
  const auto buffers_at = r.pos();
  if (r.get<std::int32_t>("the tree's buffer count") != 1)  // OpenVDB only warns, on stderr
    r.refuse_at(buffers_at, "a tree with other than one buffer (OpenVDB 2 and later write one)");
  r.skip(sizeof(float), "the tree's background");
  const auto counts_at = r.pos();
  const auto tiles = r.get<std::uint32_t>("the root's tile count");
  const auto children = r.get<std::uint32_t>("the root's child count");
  if (std::uint64_t(tiles) * 17 + std::uint64_t(children) * (12 + 2 * 4096) > r.left())
    r.refuse_at(counts_at, std::to_string(tiles) + " root tiles and " + std::to_string(children) +
                               " root children cannot fit the " + std::to_string(r.left()) + " bytes left");
  walk_root(r, w, tiles, children);

  VdbGridPlan plan;
  plan.name = target->name;
  plan.leaves = w.leaf_active.size();
  plan.internal_nodes = w.internal5 + w.internal4;
  plan.root_tiles = tiles;
  plan.tree_bytes = w.internal5 * sizeof(Internal5) + w.internal4 * sizeof(Internal4) +
                    plan.leaves * (sizeof(Leaf) + Leaf::NUM_VALUES * sizeof(float)) + std::uint64_t(tiles + children) * 96;
  check_memory(plan.tree_bytes, "'" + path.string() + "': its VDB tree (" + std::to_string(plan.leaves) + " leaves)");

  // The leaf buffers, in the topology's order (root children in key order, then mask order).
  for (std::size_t leaf = 0; leaf < w.leaf_active.size();) w.buffers(leaf);
  if (r.pos() > target->end_pos)
    r.refuse_at(target->end_pos, "the grid's data runs past its end offset");
  return plan;
}

}  // namespace voxrig::detail
