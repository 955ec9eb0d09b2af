// The .vxs codec (see vxs.hpp; the byte layout is in docs/vxs-format.md).
#include "voxrig/io/vdb_io.hpp"
#include "voxrig/codec/vxs.hpp"

#include <lzma.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>

#include <unistd.h>

#include "voxrig/codec/label_coder.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace fs = std::filesystem;

namespace voxrig {

namespace {

constexpr std::array<std::uint8_t, 8> kMagic = {0x89, 'V', 'X', 'S', 0x0d, 0x0a, 0x1a, 0x0a};
constexpr std::size_t kCrcBytes = 4;
// Header flags.
enum : std::uint8_t {
  kLossless = 1,
  kCull = 2,
  kSpacing = 4,     // spacing stored (else 1, 1, 1)
  kOrigin = 8,      // origin stored (else 0, 0, 0)
  kDirection = 16,  // direction stored (else the identity)
  kEuclidean = 32,
  kWeights = 64,    // chamfer weights stored (else those the grid's spacing gives)
  kParams = 128,    // thinness and alpha stored (else 2 and 0.9)
};
constexpr std::uint32_t kMaxDict = 64u << 20;

// ---- little-endian bytes ---------------------------------------------------------------------

class Writer {
 public:
  std::vector<std::uint8_t> out;
  template <class T>
  void put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    std::array<std::uint8_t, sizeof(T)> b;
    std::memcpy(b.data(), &v, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b.begin(), b.end());
    out.insert(out.end(), b.begin(), b.end());
  }
  void varint(std::uint64_t v) {
    while (v >= 0x80) out.push_back(std::uint8_t(v | 0x80)), v >>= 7;
    out.push_back(std::uint8_t(v));
  }
  void zigzag(std::int64_t v) { varint((std::uint64_t(v) << 1) ^ std::uint64_t(v >> 63)); }
};

class Reader {
 public:
  Reader(std::span<const std::uint8_t> b, const char* what) : b_(b), what_(what) {}
  template <class T>
  T get() {
    need(sizeof(T));
    std::array<std::uint8_t, sizeof(T)> x;
    std::memcpy(x.data(), b_.data() + at_, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(x.begin(), x.end());
    at_ += sizeof(T);
    T v;
    std::memcpy(&v, x.data(), sizeof(T));
    return v;
  }
  std::uint64_t varint() {
    std::uint64_t v = 0;
    for (int shift = 0;; shift += 7) {
      need(1);
      const std::uint8_t c = b_[at_++];
      if (shift == 63 && c > 1) fail("a number does not fit 64 bits");
      v |= std::uint64_t(c & 0x7f) << shift;
      if (!(c & 0x80)) return v;
    }
  }
  std::int64_t zigzag() {
    const std::uint64_t u = varint();
    return std::int64_t(u >> 1) ^ -std::int64_t(u & 1);
  }
  bool done() const { return at_ == b_.size(); }
  std::size_t left() const { return b_.size() - at_; }
  [[noreturn]] void fail(const std::string& why) const {
    throw InvalidData(std::string("corrupt .vxs ") + what_ + ": " + why);
  }

 private:
  void need(std::size_t n) const {
    if (b_.size() - at_ < n) fail("it ends early");
  }
  std::span<const std::uint8_t> b_;
  std::size_t at_ = 0;
  const char* what_;
};

std::uint32_t crc32_of(std::span<const std::uint8_t> b) {
  uLong c = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths: feed in blocks.
  for (std::size_t at = 0; at < b.size();) {
    const std::size_t n = std::min<std::size_t>(b.size() - at, 1u << 30);
    c = crc32(c, b.data() + at, uInt(n));
    at += n;
  }
  return std::uint32_t(c);
}

std::vector<std::uint8_t> xz_encode(std::span<const std::uint8_t> in, int preset, lzma_check check) {
  std::vector<std::uint8_t> out(lzma_stream_buffer_bound(in.size()));
  std::size_t pos = 0;
  const lzma_ret r = lzma_easy_buffer_encode(std::uint32_t(preset), check, nullptr, in.data(), in.size(), out.data(),
                                             &pos, out.size());
  if (r != LZMA_OK) throw Error("xz compression failed (liblzma error " + std::to_string(int(r)) + ")");
  out.resize(pos);
  return out;
}

// The dictionary for a body: the preset's, but no larger than the body (rounded up to a power
// of two, at least 4 KiB), so that decoding a small file needs little memory.
std::uint32_t dict_for(std::size_t n, int preset) {
  lzma_options_lzma o;
  lzma_lzma_preset(&o, std::uint32_t(preset));
  std::uint32_t d = 4096;
  while (d < n && d < o.dict_size) d *= 2;
  return std::min(d, o.dict_size);
}

// Raw LZMA2 (xz's coder without the .xz container, whose index and footer would cost ~60 bytes
// a file): our header holds the dictionary size and our CRC-32 covers the bytes.
std::vector<std::uint8_t> lzma2_encode(std::span<const std::uint8_t> in, int preset, std::uint32_t dict) {
  lzma_options_lzma o;
  lzma_lzma_preset(&o, std::uint32_t(preset));
  o.dict_size = dict;
  const lzma_filter filters[2] = {{LZMA_FILTER_LZMA2, &o}, {LZMA_VLI_UNKNOWN, nullptr}};
  std::vector<std::uint8_t> out(in.size() + in.size() / 16 + 1024);
  std::size_t pos = 0;
  const lzma_ret r = lzma_raw_buffer_encode(filters, nullptr, in.data(), in.size(), out.data(), &pos, out.size());
  if (r != LZMA_OK) throw Error("LZMA2 compression failed (liblzma error " + std::to_string(int(r)) + ")");
  out.resize(pos);
  return out;
}

std::vector<std::uint8_t> lzma2_decode(std::span<const std::uint8_t> in, std::uint64_t expect, std::uint32_t dict) {
  check_memory(expect + dict, "the .vxs body");
  std::vector<std::uint8_t> out(expect);
  lzma_options_lzma o;
  lzma_lzma_preset(&o, 6);
  o.dict_size = dict;
  const lzma_filter filters[2] = {{LZMA_FILTER_LZMA2, &o}, {LZMA_VLI_UNKNOWN, nullptr}};
  std::size_t in_pos = 0, out_pos = 0;
  const lzma_ret r = lzma_raw_buffer_decode(filters, nullptr, in.data(), &in_pos, in.size(), out.data(), &out_pos,
                                            out.size());
  if ((r != LZMA_OK && r != LZMA_STREAM_END) || in_pos != in.size() || out_pos != expect)
    throw InvalidData("corrupt .vxs body: it does not decode to the " + std::to_string(expect) +
                      " bytes its header states");
  return out;
}

// ---- the mask payload ------------------------------------------------------------------------

// Run ends of one row: begin, end (exclusive), begin, end, ...
// Background is skipped eight bytes at a time (first_nonzero), and so is object: a word with no
// zero byte (the exact has-zero test of Mycroft's trick) is wholly inside the run.
void row_ends(const std::uint8_t* row, int nx, std::vector<std::int32_t>& ends) {
  ends.clear();
  constexpr std::uint64_t ones = 0x0101010101010101ull, highs = 0x8080808080808080ull;
  for (int i = 0; i < nx;) {
    i += first_nonzero(row + i, nx - i);
    if (i >= nx) break;
    ends.push_back(i);
    for (; i + 8 <= nx; i += 8) {
      std::uint64_t w;
      std::memcpy(&w, row + i, 8);
      if ((w - ones) & ~w & highs) break;  // a zero byte in these eight
    }
    while (i < nx && row[i]) ++i;
    ends.push_back(i);
  }
}

// ---- header ----------------------------------------------------------------------------------

bool identity(const std::array<double, 9>& d) {
  return d == std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1};
}

struct Lengths {
  std::uint32_t dict = 4096;
  std::uint64_t packed = 0;
};

void put_header(Writer& w, const VxsInfo& in, const Lengths& len) {
  w.out.insert(w.out.end(), kMagic.begin(), kMagic.end());
  w.put<std::uint16_t>(in.version);
  w.put<std::uint8_t>(std::uint8_t(in.payload));
  const Geometry& g = in.grid;
  const bool euclid = in.metric.kind == MetricKind::euclidean;
  const bool weights = !euclid && !(in.metric.weights == ChamferWeights::for_spacing(g.spacing));
  const bool params = in.thinness != 2.0 || in.alpha != 0.9;
  std::uint8_t flags = (in.lossless ? kLossless : 0) | (in.cull_distance ? kCull : 0) |
                       (g.spacing != std::array<double, 3>{1, 1, 1} ? kSpacing : 0) |
                       (g.origin != std::array<double, 3>{0, 0, 0} ? kOrigin : 0) | (identity(g.direction) ? 0 : kDirection) |
                       (euclid ? kEuclidean : 0) | (weights ? kWeights : 0) | (params ? kParams : 0);
  w.put<std::uint8_t>(flags);
  if (in.version >= 2 && in.payload == VxsPayload::labels) w.put<std::uint8_t>(std::uint8_t(in.type));
  for (int d : g.dims) w.varint(std::uint64_t(d));
  if (flags & kSpacing) for (double x : g.spacing) w.put<double>(x);
  if (flags & kOrigin) for (double x : g.origin) w.put<double>(x);
  if (flags & kDirection) for (double x : g.direction) w.put<double>(x);
  if (flags & kWeights) for (int x : in.metric.weights.octant_weights()) w.varint(std::uint64_t(x));
  if (flags & kParams) w.put<double>(in.thinness), w.put<double>(in.alpha);
  if (flags & kCull) w.put<double>(*in.cull_distance);
  w.varint(in.object_voxels);
  w.varint(in.skeletal_voxels);
  w.varint(in.body_bytes);
  w.varint(len.dict);
  w.varint(len.packed);
}

// Parses the header (everything before the packed body); `header` is its length. Checks that
// make the fields meaningful come in check_header(), after the checksum.
VxsInfo read_header(std::span<const std::uint8_t> file, Lengths& len, std::size_t& header, std::uint8_t& flags) {
  Reader r(file.subspan(kMagic.size()), "header");
  VxsInfo in;
  in.version = r.get<std::uint16_t>();
  in.payload = VxsPayload(r.get<std::uint8_t>());
  flags = r.get<std::uint8_t>();
  if (in.version > kVxsVersion) return in;  // its layout may differ: say so, not more
  if (in.version >= 2 && in.payload == VxsPayload::labels) {
    const std::uint8_t t = r.get<std::uint8_t>();
    if (t > std::uint8_t(VoxelType::i32)) throw InvalidData("corrupt .vxs header: labels of an unknown or float voxel type");
    in.type = VoxelType(t);
  }
  for (int& d : in.grid.dims) {
    const std::uint64_t v = r.varint();
    d = v > std::uint64_t(std::numeric_limits<int>::max()) ? -1 : int(v);
  }
  if (flags & kSpacing) for (double& x : in.grid.spacing) x = r.get<double>();
  if (flags & kOrigin) for (double& x : in.grid.origin) x = r.get<double>();
  if (flags & kDirection) for (double& x : in.grid.direction) x = r.get<double>();
  std::array<int, 7> w{};
  if (flags & kWeights)
    for (int& x : w) {
      const std::uint64_t v = r.varint();
      x = v > 65535 ? 0 : int(v);
    }
  if (flags & kParams) in.thinness = r.get<double>(), in.alpha = r.get<double>();
  if (flags & kCull) in.cull_distance = r.get<double>();
  in.object_voxels = r.varint();
  in.skeletal_voxels = r.varint();
  in.body_bytes = r.varint();
  const std::uint64_t dict = r.varint();
  len.dict = dict > kMaxDict ? 0 : std::uint32_t(dict);
  len.packed = r.varint();
  header = file.size() - r.left();
  if (flags & kWeights) {
    in.metric = Metric{};
    for (int x : w)
      if (x < 1) throw InvalidData("corrupt .vxs header: a chamfer weight out of range");
    in.metric.weights = ChamferWeights::from_octant_weights(w);
  }
  return in;
}

// Checks magic, length and checksum, then parses the header; `at` is where the body starts.
VxsInfo parse_header(std::span<const std::uint8_t> file, Lengths& len, std::size_t& at) {
  if (file.size() < kMagic.size() || !std::equal(kMagic.begin(), kMagic.end(), file.begin()))
    throw InvalidData("not a .vxs file (its first bytes are not the .vxs signature)");
  const std::size_t min_size = kMagic.size() + 4 + kCrcBytes;
  if (file.size() < min_size) throw InvalidData("truncated .vxs file: " + std::to_string(file.size()) + " bytes");
  Reader crc_at(file.subspan(file.size() - kCrcBytes), "checksum");
  const std::uint32_t stored = crc_at.get<std::uint32_t>();
  const bool crc_ok = crc32_of(file.first(file.size() - kCrcBytes)) == stored;
  std::uint8_t flags = 0;
  VxsInfo in;
  try {
    in = read_header(file.first(file.size() - kCrcBytes), len, at, flags);
  } catch (const InvalidData&) {
    if (crc_ok) throw;
    throw InvalidData("truncated or corrupt .vxs file: " + std::to_string(file.size()) + " bytes, checksum mismatch");
  }
  in.file_bytes = file.size();
  if (crc_ok && in.version > kVxsVersion)
    throw InvalidData(".vxs version " + std::to_string(in.version) + " is newer than this voxrig reads (" +
                      std::to_string(kVxsVersion) + ")");
  const std::uint64_t have = file.size() - kCrcBytes - at;
  if (len.packed > have)
    throw InvalidData("truncated .vxs file: " + std::to_string(file.size()) + " bytes, its header states " +
                      (len.packed > (1ull << 62) ? std::string("more") : std::to_string(at + len.packed + kCrcBytes)));
  if (!crc_ok) throw InvalidData("corrupt .vxs file: checksum mismatch (the file was changed or damaged)");
  if (len.packed != have) throw InvalidData("corrupt .vxs file: bytes after its body");
  if (in.version == 0) throw InvalidData("corrupt .vxs header: version 0");
  const auto payload = std::uint8_t(in.payload);
  if (payload < 1 || payload > 4) throw InvalidData("corrupt .vxs header: unknown payload kind " + std::to_string(payload));
  if (in.payload == VxsPayload::labels && in.version < 2) throw InvalidData("corrupt .vxs header: labels in a version 1 file");
  in.lossless = flags & kLossless;
  try {
    in.grid.validate();
  } catch (const InvalidData& e) {
    throw InvalidData(std::string("corrupt .vxs header: ") + e.what());
  }
  for (double x : in.grid.spacing)
    if (!(x >= 1e-12 && x <= 1e12)) throw InvalidData("corrupt .vxs header: a spacing outside [1e-12, 1e12] mm");
  if (flags & kEuclidean) {
    if (flags & kWeights) throw InvalidData("corrupt .vxs header: chamfer weights for a Euclidean metric");
    in.metric = Metric::for_grid(MetricKind::euclidean, in.grid);
  } else if (!(flags & kWeights)) {
    in.metric = Metric::for_grid(MetricKind::chamfer, in.grid);
  }
  if (!std::isfinite(in.thinness) || in.thinness < 0 || in.thinness >= in.metric.max_thinness())
    throw InvalidData("corrupt .vxs header: thinness out of range");
  if (!std::isfinite(in.alpha) || in.alpha < 0 || in.alpha > 1) throw InvalidData("corrupt .vxs header: alpha out of range");
  if (in.cull_distance && (!std::isfinite(*in.cull_distance) || *in.cull_distance <= 0))
    throw InvalidData("corrupt .vxs header: culling distance out of range");
  if (in.payload == VxsPayload::labels) {
    // Stored as coded: no LZMA2 stage.
    if (len.dict != 0 || len.packed != in.body_bytes) throw InvalidData("corrupt .vxs header: a labels body must be stored");
  } else if (len.dict < 4096) {
    throw InvalidData("corrupt .vxs header: dictionary size out of range");
  }
  const std::uint64_t voxels = in.grid.voxel_count();
  if (in.object_voxels > voxels || in.skeletal_voxels > in.object_voxels)
    throw InvalidData("corrupt .vxs header: more object or skeletal voxels than the grid holds");
  if ((in.payload == VxsPayload::skeleton) != (in.skeletal_voxels > 0))
    throw InvalidData("corrupt .vxs header: skeletal voxels do not match its payload");
  return in;
}

Compressed finish(VxsInfo info, const std::vector<std::uint8_t>& body, int preset) {
  info.body_bytes = body.size();
  Lengths len;
  const bool stored = info.payload == VxsPayload::labels;
  info.version = stored ? 2 : 1;  // the older payloads keep the layout older readers know
  len.dict = stored ? 0 : dict_for(body.size(), preset);
  const std::vector<std::uint8_t> packed = stored ? body : lzma2_encode(body, preset, len.dict);
  len.packed = packed.size();
  Writer w;
  put_header(w, info, len);
  w.out.insert(w.out.end(), packed.begin(), packed.end());
  w.put<std::uint32_t>(crc32_of(w.out));
  Compressed c;
  info.file_bytes = w.out.size();
  c.info = info;
  c.bytes = std::move(w.out);
  return c;
}

std::vector<std::uint8_t> encode_skeleton(const Skeleton& s) {
  Writer w;
  const Geometry& g = s.grid;
  std::uint64_t last = 0;
  bool first = true;
  for (const SkeletalVoxel& v : s.voxels) {
    const std::uint64_t at = std::uint64_t(v.voxel[0]) +
                             std::uint64_t(g.dims[0]) * (std::uint64_t(v.voxel[1]) + std::uint64_t(g.dims[1]) * std::uint64_t(v.voxel[2]));
    w.varint(first ? at : at - last - 1);  // raster order: strictly increasing
    last = at, first = false;
  }
  const bool integer = s.metric.kind == MetricKind::chamfer;
  for (const SkeletalVoxel& v : s.voxels) {
    if (integer) w.varint(std::uint64_t(v.dt));
    else w.put<double>(v.dt);
  }
  if (s.lossless) {
    std::uint8_t byte = 0;
    for (std::size_t i = 0; i < s.voxels.size(); ++i) {
      if (s.voxels[i].cmb) byte |= std::uint8_t(1u << (i % 8));
      if (i % 8 == 7 || i + 1 == s.voxels.size()) w.out.push_back(byte), byte = 0;
    }
  }
  return std::move(w.out);
}

Skeleton decode_skeleton(std::span<const std::uint8_t> body, const VxsInfo& in) {
  Reader r(body, "skeleton");
  const std::uint64_t n = in.skeletal_voxels, voxels = in.grid.voxel_count();
  if (n == 0) r.fail("no skeletal voxels");
  if (n > body.size()) r.fail("more skeletal voxels than its body can hold");
  Skeleton s = in.skeleton_header();
  s.voxels.resize(n);
  const auto nx = std::uint64_t(in.grid.dims[0]), ny = std::uint64_t(in.grid.dims[1]);
  std::uint64_t at = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::uint64_t d = r.varint();
    if (i > 0 && (d >= voxels || at + 1 + d < at)) r.fail("a voxel index outside the grid");
    at = i == 0 ? d : at + 1 + d;
    if (at >= voxels) r.fail("a voxel index outside the grid");
    s.voxels[i].voxel = {int(at % nx), int(at / nx % ny), int(at / (nx * ny))};
  }
  // A DT is at most the distance to the background layer around the grid along any axis,
  // (n + 1) / 2 steps of that axis: a larger radius is damage (and would make huge balls).
  const bool integer = in.metric.kind == MetricKind::chamfer;
  double largest = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double steps = std::floor((double(in.grid.dims[std::size_t(a)]) + 1) / 2);
    const double step = integer ? double(in.metric.weights(a == 0, a == 1, a == 2)) : in.grid.spacing[std::size_t(a)];
    largest = std::min(largest, steps * step);
  }
  for (auto& v : s.voxels) {
    if (integer) {
      const std::uint64_t dt = r.varint();
      if (dt == 0 || double(dt) > std::min(largest, 65535.0)) r.fail("a radius larger than its grid allows");
      v.dt = double(dt);
    } else {
      v.dt = r.get<double>();
      if (!std::isfinite(v.dt) || v.dt <= 0 || v.dt > largest) r.fail("a radius larger than its grid allows");
    }
  }
  if (in.lossless) {
    if (r.left() != (n + 7) / 8) r.fail("its flag bits do not match its voxel count");
    std::uint8_t byte = 0;
    for (std::uint64_t i = 0; i < n; ++i) {
      if (i % 8 == 0) byte = r.get<std::uint8_t>();
      s.voxels[i].cmb = (byte >> (i % 8)) & 1;
      s.cmb_voxels += s.voxels[i].cmb;
    }
  }
  if (!r.done()) r.fail("bytes left over after its last field");
  return s;
}

Mask regrow_skeleton(const Skeleton& s, Progress& progress) {
  std::vector<Ball> balls;
  balls.reserve(s.voxels.size());
  for (const auto& v : s.voxels) balls.push_back({Vec3(v.voxel[0], v.voxel[1], v.voxel[2]), v.dt});
  return regrow(s.grid, balls, {.metric = s.metric}, progress);
}

}  // namespace

// ---- public ----------------------------------------------------------------------------------

void CompressOptions::validate() const {
  skeleton.validate();
  tree.validate();
  if (preset < 0 || preset > 9) throw InvalidArgument("xz preset must be 0..9");
}

std::vector<std::uint8_t> encode_mask_rows(const Mask& mask) {
  Writer w;
  const int nx = mask.nx();
  std::vector<std::int32_t> ends, prev;
  for (int k = 0; k < mask.nz(); ++k) {
    prev.clear();
    for (int j = 0; j < mask.ny(); ++j) {
      row_ends(&mask(0, j, k), nx, ends);
      if (!ends.empty() && ends.size() == prev.size()) {
        w.varint(0);
        for (std::size_t e = 0; e < ends.size(); ++e) w.zigzag(std::int64_t(ends[e]) - prev[e]);
      } else {
        w.varint(ends.size() / 2 + 1);
        std::int32_t last = 0;
        for (std::int32_t e : ends) w.varint(std::uint64_t(e - last)), last = e;
      }
      std::swap(ends, prev);
    }
  }
  return std::move(w.out);
}

Mask decode_mask_rows(std::span<const std::uint8_t> body, const Geometry& grid) {
  Reader r(body, "mask");
  Mask m(grid);
  const int nx = grid.dims[0];
  std::vector<std::int64_t> ends, prev;
  for (int k = 0; k < grid.dims[2]; ++k) {
    prev.clear();
    for (int j = 0; j < grid.dims[1]; ++j) {
      const std::uint64_t token = r.varint();
      ends.clear();
      if (token == 0) {
        if (prev.empty()) r.fail("a row repeats the ends of a row without runs");
        for (std::int64_t p : prev) {
          const std::int64_t d = r.zigzag();
          if (d < -std::int64_t(nx) || d > std::int64_t(nx)) r.fail("a run end outside its row");
          ends.push_back(p + d);
        }
      } else {
        const std::uint64_t runs = token - 1;
        if (runs > std::uint64_t(nx + 1) / 2) r.fail("more runs in a row than it has voxels");
        std::int64_t at = 0;
        for (std::uint64_t e = 0; e < 2 * runs; ++e) {
          const std::uint64_t d = r.varint();
          if (d > std::uint64_t(nx)) r.fail("a run end outside its row");
          at += std::int64_t(d);
          ends.push_back(at);
        }
      }
      // Ends strictly increase inside [0, nx]; a run after the first starts after a gap.
      for (std::size_t e = 0; e < ends.size(); ++e) {
        if (ends[e] < 0 || ends[e] > nx || (e > 0 && ends[e] <= ends[e - 1]))
          r.fail("run ends out of order or outside their row");
      }
      std::uint8_t* row = &m(0, j, k);
      for (std::size_t e = 0; e + 1 < ends.size(); e += 2) std::fill(row + ends[e], row + ends[e + 1], std::uint8_t(1));
      std::swap(ends, prev);
    }
  }
  if (!r.done()) r.fail("bytes left over after its last row");
  return m;
}

std::vector<std::uint8_t> encode_mask_bits(const Mask& mask) {
  std::vector<std::uint8_t> out((mask.size() + 7) / 8, 0);
  const std::uint8_t* p = mask.data();
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (p[i]) out[i / 8] |= std::uint8_t(1u << (i % 8));
  return out;
}

Mask decode_mask_bits(std::span<const std::uint8_t> body, const Geometry& grid) {
  Mask m(grid);
  if (body.size() != (m.size() + 7) / 8) throw InvalidData("corrupt .vxs bits: their length does not match the grid");
  std::uint8_t* p = m.data();
  for (std::size_t i = 0; i < m.size(); ++i) p[i] = (body[i / 8] >> (i % 8)) & 1;
  if (m.size() % 8 && (body.back() >> (m.size() % 8)))
    throw InvalidData("corrupt .vxs bits: bits set past the last voxel");
  return m;
}

Compressed compress(const Mask& mask, const CompressOptions& opt, Progress& progress) {
  opt.validate();
  mask.geometry().validate();
  const std::size_t object = count_nonzero(mask);
  if (object == 0) throw InvalidData("the object is empty: nothing to compress");
  SkeletonOptions so = opt.skeleton;
  so.lossless = opt.lossless;
  const ResolvedSkeleton r = so.resolve(mask.geometry());  // also what tree_of() skeletonises the decoded mask with
  VxsInfo info;
  static_cast<Provenance&>(info) = Provenance::of(mask.geometry(), r, opt.tree, object);
  Compressed best;
  if (!opt.lossless || opt.lossless_skeleton) {
    progress.update("skeleton", 0.0);
    const Skeleton s = extract_skeleton(mask, r, progress);
    if (s.voxels.empty())
      throw InvalidData("the skeleton is empty at thinness " + std::to_string(s.thinness) + ": lower --thinness");
    progress.check();
    VxsInfo sk = info;
    sk.payload = VxsPayload::skeleton;
    sk.skeletal_voxels = s.voxels.size();
    best = finish(sk, encode_skeleton(s), opt.preset);
    best.skeleton_candidate = best.bytes.size();
  }
  progress.update("code", 0.5);
  if (opt.lossless) {
    // The row coding (with its bit-plane alternative) and the context-modelled labels coding of
    // the mask's two values, side by side; the smallest is kept. The labels body is stored as it
    // is, but the rows (and bits) bodies go through LZMA2, which at preset 9 took 48 of the
    // 53 ms of the head CT's bone mask. So each is first packed at preset 1 (hc4, about 6x
    // faster): where the labels body is under kHopeless of that size, preset 9 cannot close the gap
    // (it came within 0.85-0.92 of preset 1 on every mask measured) and is skipped; elsewhere the
    // body is coded at the options' preset as before and the smallest file wins.
    constexpr double kHopeless = 0.7;
    std::vector<std::uint8_t> rows_body, bits_body;
    std::size_t rows_quick = 0, bits_quick = 0;
    Compressed l;
    const bool estimate = opt.preset > 1 && !opt.every_candidate;
    auto quick = [&](const std::vector<std::uint8_t>& body) {
      return estimate ? lzma2_encode(body, 1, dict_for(body.size(), 1)).size() : 0;
    };
    tbb::parallel_invoke(
        [&] {
          rows_body = encode_mask_rows(mask);
          rows_quick = quick(rows_body);
          // One bit a voxel pays only where runs are short (noise): its body is voxels/8 bytes,
          // the rows' about one byte a run end. Skip coding it where the rows are far smaller.
          if (rows_body.size() * 4 > (mask.size() + 7) / 8) {
            bits_body = encode_mask_bits(mask);
            bits_quick = quick(bits_body);
          }
        },
        [&] {
          VxsInfo mk = info;
          mk.payload = VxsPayload::labels;
          l = finish(mk, encode_labels(mask, progress), opt.preset);
        });
    const std::uint64_t labels = l.bytes.size();
    const auto hopeless = [&](std::size_t quick_size) { return estimate && double(labels) < kHopeless * double(quick_size); };
    // Chosen in the order the candidates always were: the rows, the bits where strictly smaller, the labels where strictly smaller.
    std::optional<Compressed> m;
    std::uint64_t rows = 0, bits = 0;
    const auto consider = [&](const std::vector<std::uint8_t>& body, std::size_t quick_size, VxsPayload payload, std::uint64_t& size) {
      if (body.empty() || hopeless(quick_size)) return;
      VxsInfo mk = info;
      mk.payload = payload;
      Compressed c = finish(mk, body, opt.preset);
      size = c.bytes.size();
      if (!m || c.bytes.size() < m->bytes.size()) m = std::move(c);
    };
    consider(rows_body, rows_quick, VxsPayload::mask, rows);
    consider(bits_body, bits_quick, VxsPayload::bits, bits);
    if (!m || labels < m->bytes.size()) m = std::move(l);
    const std::uint64_t sk = best.skeleton_candidate;
    if (best.bytes.empty() || m->bytes.size() <= best.bytes.size()) best = std::move(*m);
    best.skeleton_candidate = sk, best.mask_candidate = rows, best.bits_candidate = bits, best.labels_candidate = labels;
  }
  progress.update("code", 1.0);
  return best;
}

bool keeps_labels(const AnyGrid& volume, std::size_t max_values) {
  if (std::holds_alternative<Grid<float>>(volume) || std::holds_alternative<Grid<double>>(volume)) return false;
  const auto counts = label_counts(volume, max_values);
  if (!counts) return false;
  for (const LabelCount& c : *counts)
    if (c.label != 0 && c.label != 1) return true;
  return false;
}

Compressed compress_labels(const AnyGrid& labels, const CompressOptions& opt, Progress& progress) {
  opt.validate();
  if (!opt.lossless) throw InvalidArgument("a label map is compressed losslessly (--lossless)");
  const Geometry& g = geometry_of(labels);
  g.validate();
  VxsInfo info;
  info.payload = VxsPayload::labels;
  info.version = 2;
  info.type = type_of(labels);
  if (info.type == VoxelType::f32 || info.type == VoxelType::f64)
    throw InvalidArgument("labels are integers; this volume holds " + std::string(to_string(info.type)) + " values");
  SkeletonOptions so = opt.skeleton;
  so.lossless = true;
  const std::uint64_t objects = std::visit(
      [](const auto& v) {
        std::uint64_t n = 0;
        for (std::size_t i = 0; i < v.size(); ++i) n += v.data()[i] != 0;
        return n;
      },
      labels);
  static_cast<Provenance&>(info) = Provenance::of(g, so.resolve(g), opt.tree, objects);
  progress.update("code", 0.0);
  Compressed c = finish(info, encode_labels(labels, progress), opt.preset);
  c.labels_candidate = c.bytes.size();
  progress.update("code", 1.0);
  return c;
}

VxsInfo vxs_info(std::span<const std::uint8_t> file) {
  Lengths len;
  std::size_t at = 0;
  return parse_header(file, len, at);
}

Decompressed decompress(std::span<const std::uint8_t> file, Progress& progress) {
  Lengths len;
  std::size_t at = 0;
  Decompressed d;
  d.info = parse_header(file, len, at);
  const VxsInfo& in = d.info;
  // Bounds on the body before allocating it: a mask row costs at most 1 + 10 bytes a run end.
  const std::uint64_t rows = std::uint64_t(in.grid.dims[1]) * std::uint64_t(in.grid.dims[2]);
  const std::uint64_t bound = in.payload == VxsPayload::mask     ? rows * 10 + in.grid.voxel_count() * 10 + 16
                              : in.payload == VxsPayload::bits   ? (in.grid.voxel_count() + 7) / 8
                              : in.payload == VxsPayload::labels ? in.body_bytes  // stored: its length was checked
                                                                 : in.skeletal_voxels * 20 + 16;
  if (in.body_bytes > bound) throw InvalidData("corrupt .vxs header: a body larger than its grid allows");
  check_memory(grid_bytes(in.grid.dims[0], in.grid.dims[1], in.grid.dims[2], 1), "the decompressed volume");
  progress.update("decompress", 0.0);
  if (in.payload == VxsPayload::labels) {
    d.labels = decode_labels(file.subspan(at, len.packed), in.grid, in.type, progress);
    d.mask = Mask(in.grid, Mask::Uninitialized{});
    std::visit(
        [&](const auto& v) {
          std::uint8_t* m = d.mask.data();
          const auto* src = v.data();
          tbb::parallel_for(tbb::blocked_range<std::size_t>(0, v.size(), 1 << 18), [&](const auto& r) {
            std::uint8_t* __restrict out = m + r.begin();
            const auto* __restrict in = src + r.begin();
            for (std::size_t i = 0, n = r.size(); i < n; ++i) out[i] = in[i] != 0;
          });
        },
        *d.labels);
    if (count_nonzero(d.mask) != in.object_voxels)
      throw InvalidData("corrupt .vxs file: its labels hold a different number of object voxels than its header states");
    progress.update("decompress", 1.0);
    return d;
  }
  const std::vector<std::uint8_t> body = lzma2_decode(file.subspan(at, len.packed), in.body_bytes, len.dict);
  progress.check();
  if (in.payload != VxsPayload::skeleton) {
    d.mask = in.payload == VxsPayload::mask ? decode_mask_rows(body, in.grid) : decode_mask_bits(body, in.grid);
    if (count_nonzero(d.mask) != in.object_voxels)
      throw InvalidData("corrupt .vxs file: its mask holds a different number of voxels than its header states");
  } else {
    d.skeleton = decode_skeleton(body, in);
    d.mask = regrow_skeleton(*d.skeleton, progress);
    if (in.lossless && count_nonzero(d.mask) != in.object_voxels)
      throw InvalidData("corrupt .vxs file: its lossless skeleton regrows a different number of voxels than its header states");
  }
  progress.update("decompress", 1.0);
  return d;
}

SkeletonTree tree_of(const Decompressed& d, Progress& progress) {
  const TreeOptions to = d.info.tree_options();
  if (d.skeleton) return build_skeleton_tree(*d.skeleton, to, progress);
  const SkeletonOptions so = d.info.skeleton_options();
  const ResolvedSkeleton r = so.resolve(d.mask.geometry());
  return build_skeleton_tree(extract_skeleton(d.mask, r, progress), to, progress);
}

void write_vxs(const fs::path& path, const Compressed& c) {
  AtomicOutput out(path);
  {
    std::ofstream f(out.path(), std::ios::binary);
    f.write(reinterpret_cast<const char*>(c.bytes.data()), std::streamsize(c.bytes.size()));
    if (!f.flush()) throw IoError("cannot write '" + path.string() + "'");
  }
  out.commit();
}

std::vector<std::uint8_t> read_vxs_bytes(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw IoError("cannot read '" + path.string() + "': no such file");
  const auto size = fs::file_size(path, ec);
  if (ec) throw IoError("cannot read '" + path.string() + "': " + ec.message());
  check_memory(size, "the .vxs file");
  protect_input(path);
  std::ifstream f(path, std::ios::binary);
  std::vector<std::uint8_t> b(size);
  if (!f.read(reinterpret_cast<char*>(b.data()), std::streamsize(size))) throw IoError("cannot read '" + path.string() + "'");
  return b;
}

bool is_vxs_path(const fs::path& path) { return path.extension() == ".vxs"; }

AnchorSizes anchor_sizes(const Mask& mask) {
  AnchorSizes a;
  const std::span<const std::uint8_t> raw(mask.data(), mask.size());
  a.raw = raw.size();
  // gzip -9: deflate with the gzip wrapper (windowBits 15 + 16), as the gzip tool writes it.
  {
    z_stream z{};
    if (deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY) != Z_OK) throw Error("zlib init failed");
    std::vector<std::uint8_t> out(deflateBound(&z, uLong(raw.size())) + 64);
    z.next_in = const_cast<Bytef*>(raw.data());
    z.avail_in = uInt(raw.size());
    z.next_out = out.data();
    z.avail_out = uInt(out.size());
    const int r = deflate(&z, Z_FINISH);
    a.gzip9 = z.total_out;
    deflateEnd(&z);
    if (r != Z_STREAM_END) throw Error("gzip compression failed");
  }
  a.xz9 = xz_encode(raw, 9, LZMA_CHECK_CRC64).size();
  const fs::path dir = fs::temp_directory_path() / ("voxrig-anchor-" + std::to_string(::getpid()) + "-" +
                                                    std::to_string(reinterpret_cast<std::uintptr_t>(&mask)));
  fs::create_directories(dir);
  try {
    write_volume(dir / "mask.nrrd", AnyGrid(mask), {.compress = true});
    a.nrrd_gzip = fs::file_size(dir / "mask.nrrd");
    a.vdb = vdb_mask_bytes(mask);
  } catch (...) {
    fs::remove_all(dir);
    throw;
  }
  fs::remove_all(dir);
  return a;
}

}  // namespace voxrig
