// Context-modelled arithmetic coding of label volumes (see label_coder.hpp).
#include "voxrig/codec/label_coder.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <unordered_set>

#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"

namespace voxrig {

namespace {

// ---- adaptive binary decisions ----------------------------------------------------------------

// P(bit == 0) in 1/65536, and how often the context was seen: the step towards each new bit is
// 1/(n + 1.5) at first (a frequency count), then settles at 1/(kSettle + 1.5).
struct Bit {
  std::uint16_t p = 32768;
  std::uint8_t n = 0;
};
constexpr int kSettle = 30;

constexpr std::array<std::uint32_t, kSettle + 1> make_steps() {
  std::array<std::uint32_t, kSettle + 1> s{};
  for (int n = 0; n <= kSettle; ++n) s[std::size_t(n)] = std::uint32_t(65536.0 / (n + 1.5));
  return s;
}
constexpr auto kStep = make_steps();

inline void adapt(Bit& b, int bit) {
  const std::int32_t target = bit ? 0 : 65535;
  std::int32_t p = b.p;
  p += std::int32_t((std::int64_t(target - p) * kStep[b.n]) >> 16);
  b.p = std::uint16_t(std::clamp(p, 48, 65535 - 48));
  if (b.n < kSettle) ++b.n;
}

// LZMA's range coder (carry propagation through a cached byte), with 16-bit probabilities.
class Encoder {
 public:
  explicit Encoder(std::vector<std::uint8_t>& out) : out_(out) {}
  int bit(Bit& b, int bit) {
    const std::uint32_t bound = (range_ >> 16) * b.p;
    if (!bit) {
      range_ = bound;
    } else {
      low_ += bound;
      range_ -= bound;
    }
    adapt(b, bit);
    while (range_ < (1u << 24)) range_ <<= 8, shift_low();
    return bit;
  }
  void finish() {
    for (int i = 0; i < 5; ++i) shift_low();
  }
  static constexpr std::size_t overrun() { return 0; }

 private:
  void shift_low() {
    if (std::uint32_t(low_) < 0xFF000000u || (low_ >> 32) != 0) {
      const auto carry = std::uint8_t(low_ >> 32);
      std::uint8_t temp = cache_;
      do {
        out_.push_back(std::uint8_t(temp + carry));
        temp = 0xFF;
      } while (--cache_size_ != 0);
      cache_ = std::uint8_t(low_ >> 24);
    }
    ++cache_size_;
    low_ = (low_ & 0x00FFFFFFu) << 8;
  }
  std::vector<std::uint8_t>& out_;
  std::uint64_t low_ = 0;
  std::uint32_t range_ = 0xFFFFFFFFu;
  std::uint8_t cache_ = 0;
  std::uint64_t cache_size_ = 1;
};

class Decoder {
 public:
  explicit Decoder(std::span<const std::uint8_t> in) : p_(in.data()), end_(in.data() + in.size()) {
    for (int i = 0; i < 5; ++i) code_ = (code_ << 8) | next();
  }
  int bit(Bit& b, int) {
    const std::uint32_t bound = (range_ >> 16) * b.p;
    int bit;
    if (code_ < bound) {
      range_ = bound;
      bit = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      bit = 1;
    }
    adapt(b, bit);
    while (range_ < (1u << 24)) range_ <<= 8, code_ = (code_ << 8) | next();
    return bit;
  }
  /// Bytes read past the end (0 for an intact stream).
  std::size_t overrun() const { return overrun_; }
  std::size_t left() const { return std::size_t(end_ - p_); }

 private:
  std::uint32_t next() {
    if (p_ < end_) return *p_++;
    ++overrun_;
    return 0;
  }
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  std::uint32_t range_ = 0xFFFFFFFFu, code_ = 0;
  std::size_t overrun_ = 0;
};

[[noreturn]] void corrupt(const std::string& why) { throw InvalidData("corrupt .vxs labels: " + why); }

// ---- the model --------------------------------------------------------------------------------

struct Model {
  std::array<Bit, 1024> same_left;                 // by which neighbours hold the left voxel's label
  std::array<std::array<Bit, 16>, 2> clear;        // a stretch without change, by its length class
  std::array<std::array<Bit, 32>, 2> gamma_more;   // Elias-gamma: one more bit
  std::array<std::array<Bit, 32>, 32> gamma_bits;  // its bits, by length and place
  std::array<std::array<Bit, 4>, 9> same_as;       // v == the i-th distinct neighbour, by its count
  std::array<Bit, 4096> tree;                      // palette index, the top 12 bits
  std::array<Bit, 32> low_bits;                    // palette index, the rest
};

template <class T>
struct Palette {
  std::vector<T> values;  // increasing
  int bits = 0;           // of an index
  std::size_t index(T v) const {
    return std::size_t(std::lower_bound(values.begin(), values.end(), v) - values.begin());
  }
};

// Encoder and decoder walk the volume with the same code: `D` decodes into `vol` (the coder's
// `bit` returns the decision), otherwise it encodes what `vol` holds.
template <bool D, class T, class C>
struct SlabCoder {
  T* vol;
  int nx, ny;
  const Palette<T>& pal;
  C& coder;
  Model& m;
  const T* virt;  // a row of the first palette value, for the first row of a slab

  // Truncated Elias gamma of v in [1, max].
  std::uint64_t gamma(std::uint64_t v, std::uint64_t max, int cls) {
    const int top = std::bit_width(max);
    int nb = 1;
    const int want = D ? 0 : std::bit_width(v);
    while (nb < top && coder.bit(m.gamma_more[std::size_t(cls)][std::size_t(std::min(nb, 31))], D ? 0 : want > nb)) ++nb;
    std::uint64_t out = 1;
    for (int j = nb - 2; j >= 0; --j) {
      const int b = coder.bit(m.gamma_bits[std::size_t(std::min(nb, 31))][std::size_t(std::min(nb - 2 - j, 31))],
                              D ? 0 : int((v >> j) & 1));
      out = (out << 1) | std::uint64_t(b);
    }
    if constexpr (D) {
      if (out > max) corrupt("a change placed past its stretch");
    }
    return out;
  }

  // Voxel x of row `cur` is known not to hold `c`.
  void other(T* cur, int x, T c, const T* U, const T* B, const T* BD, const T* BU) {
    if (pal.values.size() == 2) {
      if constexpr (D) cur[x] = pal.values[0] == c ? pal.values[1] : pal.values[0];
      return;
    }
    const int xl = x > 0 ? x - 1 : 0, xr = x + 1 < nx ? x + 1 : x;
    const T ll = x > 1 ? cur[x - 2] : c;
    const std::array<T, 9> nb = {U[x], B[x], U[xr], BD[x], U[xl], B[xr], BU[x], B[xl], ll};
    const T v = D ? T{} : cur[x];
    // The distinct neighbours other than c, in this order, each asked in turn (most often the
    // first one answers).
    int asked = 0;
    for (int i = 0; i < 9; ++i) {
      const T w = nb[std::size_t(i)];
      if (w == c) continue;
      bool seen = false;
      for (int j = 0; j < i; ++j) seen |= nb[std::size_t(j)] == w;
      if (seen) continue;
      int count = 1;
      for (int j = i + 1; j < 9; ++j) count += nb[std::size_t(j)] == w;
      if (coder.bit(m.same_as[std::size_t(asked)][std::size_t(std::min(count, 4) - 1)], D ? 0 : v == w)) {
        if constexpr (D) cur[x] = w;
        return;
      }
      ++asked;
    }
    // A label none of the neighbours holds: its palette index.
    const std::size_t idx = D ? 0 : pal.index(v);
    std::size_t got = 0, node = 1;
    for (int j = pal.bits - 1; j >= 0; --j) {
      const int want = D ? 0 : int((idx >> j) & 1);
      const int level = pal.bits - 1 - j;
      const int b = level < 12 ? coder.bit(m.tree[node], want) : coder.bit(m.low_bits[std::size_t(std::min(j, 31))], want);
      if (level < 12) node = node * 2 + std::size_t(b);
      got = (got << 1) | std::size_t(b);
    }
    if constexpr (D) {
      if (got >= pal.values.size()) corrupt("a palette index past its palette");
      cur[x] = pal.values[got];
    }
  }

  void slab(int z0, int z1, Progress& progress) {
    const std::size_t plane = std::size_t(nx) * std::size_t(ny);
    for (int z = z0; z < z1; ++z) {
      progress.check();
      for (int y = 0; y < ny; ++y) {
        T* cur = vol + (std::size_t(z) * std::size_t(ny) + std::size_t(y)) * std::size_t(nx);
        const T* U = y > 0 ? cur - nx : (z > z0 ? cur - plane : virt);
        const T* B = z > z0 ? cur - plane : U;
        const T* BD = z > z0 && y + 1 < ny ? cur - plane + nx : B;
        const T* BU = z > z0 && y > 0 ? cur - plane - nx : B;
        row(cur, U, B, BD, BU);
        // A stream that ran dry is damage: stop now, not after decoding the rest of a huge grid
        // from zeros.
        if constexpr (D) {
          if (coder.overrun() > 8) corrupt("a slab's bytes end before its voxels");
        }
      }
    }
  }

  // The first p in [x, last) where U[p], U[p+1], B[p], B[p+1] or BD[p] is not c (else last): a
  // machine word of voxels at a time.
  static int flat_until(const T* U, const T* B, const T* BD, T c, int x, int last) {
    constexpr int kPer = int(sizeof(std::uint64_t) / sizeof(T));
    std::uint64_t cc = 0;
    for (int i = 0; i < kPer; ++i) cc = (cc << (8 * sizeof(T))) | std::uint64_t(std::make_unsigned_t<T>(c));
    int e = x;
    while (e + kPer <= last) {
      std::uint64_t a, b, d, f, g;
      std::memcpy(&a, U + e, 8);
      std::memcpy(&b, U + e + 1, 8);
      std::memcpy(&d, B + e, 8);
      std::memcpy(&f, B + e + 1, 8);
      std::memcpy(&g, BD + e, 8);
      if (((a ^ cc) | (b ^ cc) | (d ^ cc) | (f ^ cc) | (g ^ cc)) != 0) break;
      e += kPer;
    }
    while (e < last && U[e] == c && U[e + 1] == c && B[e] == c && B[e + 1] == c && BD[e] == c) ++e;
    return e;
  }

  void row(T* cur, const T* U, const T* B, const T* BD, const T* BU) {
    int x = 0;
    while (x < nx) {
      const T c = x > 0 ? cur[x - 1] : U[0];
      const int xl = x > 0 ? x - 1 : 0;
      // The stretch from x where every reference neighbour holds c.
      int e = x;
      if (U[xl] == c && B[xl] == c) {
        const int last = nx - 1;
        e = flat_until(U, B, BD, c, x, last);
        if (e == last && U[e] == c && B[e] == c && BD[e] == c) ++e;
      }
      const T ll = x > 1 ? cur[x - 2] : c;
      if (e > x) {
        const int len = e - x;
        int k = 0;
        if constexpr (!D) {
          while (k < len && cur[x + k] == c) ++k;
        }
        const int cls = ll == c;
        if (coder.bit(m.clear[std::size_t(cls)][std::size_t(std::min(int(std::bit_width(unsigned(len))), 15))], D ? 0 : k == len)) {
          if constexpr (D) std::fill(cur + x, cur + e, c);
          x = e;
          continue;
        }
        k = int(gamma(std::uint64_t(k) + 1, std::uint64_t(len), cls)) - 1;
        if constexpr (D) std::fill(cur + x, cur + x + k, c);
        x += k;
        other(cur, x, c, U, B, BD, BU);
        ++x;
        continue;
      }
      const int xr = x + 1 < nx ? x + 1 : x;
      const unsigned ctx = unsigned(U[x] == c) | unsigned(U[xr] == c) << 1 | unsigned(U[xl] == c) << 2 |
                           unsigned(B[x] == c) << 3 | unsigned(B[xr] == c) << 4 | unsigned(BD[x] == c) << 5 |
                           unsigned(BU[x] == c) << 6 | unsigned(B[xl] == c) << 7 | unsigned(ll == c) << 8 |
                           unsigned(U[x] == B[x]) << 9;
      if (coder.bit(m.same_left[ctx], D ? 0 : cur[x] == c)) {
        if constexpr (D) cur[x] = c;
      } else {
        other(cur, x, c, U, B, BD, BU);
      }
      ++x;
    }
  }
};

// Slices a slab holds (depends on the grid only): about 1 Mvoxel, at least 16 slices, but no
// more than a quarter of the grid's, so that small volumes decode on several cores.
int slab_slices(const Index3& dims) {
  const std::uint64_t plane = std::max<std::uint64_t>(std::uint64_t(dims[0]) * std::uint64_t(dims[1]), 1);
  const std::uint64_t nz = std::uint64_t(dims[2]);
  const std::uint64_t want = std::max<std::uint64_t>(std::min((nz + 3) / 4, (std::uint64_t(1) << 20) / plane), 16);
  return int(std::clamp<std::uint64_t>(want, 1, nz));
}

void put_varint(std::vector<std::uint8_t>& out, std::uint64_t v) {
  while (v >= 0x80) out.push_back(std::uint8_t(v | 0x80)), v >>= 7;
  out.push_back(std::uint8_t(v));
}

std::uint64_t get_varint(std::span<const std::uint8_t> b, std::size_t& at) {
  std::uint64_t v = 0;
  for (int shift = 0;; shift += 7) {
    if (at >= b.size()) corrupt("it ends early");
    const std::uint8_t c = b[at++];
    if (shift == 63 && c > 1) corrupt("a number does not fit 64 bits");
    v |= std::uint64_t(c & 0x7f) << shift;
    if (!(c & 0x80)) return v;
  }
}

template <class T>
std::vector<T> distinct(const Grid<T>& g) {
  if constexpr (sizeof(T) <= 2) {
    constexpr long lo = long(std::numeric_limits<T>::min());
    std::vector<char> seen(std::size_t(long(std::numeric_limits<T>::max()) - lo + 1), 0);
    const T* d = g.data();
    for (std::size_t i = 0, n = g.size(); i < n; ++i) seen[std::size_t(long(d[i]) - lo)] = 1;
    std::vector<T> out;
    for (std::size_t i = 0; i < seen.size(); ++i)
      if (seen[i]) out.push_back(T(long(i) + lo));
    return out;
  } else {
    // One lookup a run, not a voxel.
    std::unordered_set<T> seen;
    const T* d = g.data();
    for (std::size_t i = 0, n = g.size(); i < n; ++i)
      if (i == 0 || d[i] != d[i - 1]) seen.insert(d[i]);
    std::vector<T> out(seen.begin(), seen.end());
    std::sort(out.begin(), out.end());
    return out;
  }
}

template <class T>
Palette<T> make_palette(std::vector<T> values) {
  Palette<T> p;
  p.values = std::move(values);
  p.bits = std::max(1, int(std::bit_width(p.values.size() - 1)));
  return p;
}

}  // namespace

namespace {

template <class T>
std::vector<std::uint8_t> encode_grid(const Grid<T>& g, Progress& progress) {
  const Palette<T> pal = make_palette(distinct(g));
  std::vector<std::uint8_t> out;
  put_varint(out, pal.values.size());
  for (std::size_t i = 0; i < pal.values.size(); ++i) {
    if (i == 0) {
      const std::int64_t v = std::int64_t(pal.values[0]);
      put_varint(out, (std::uint64_t(v) << 1) ^ std::uint64_t(v >> 63));
    } else {
      put_varint(out, std::uint64_t(std::int64_t(pal.values[i]) - std::int64_t(pal.values[i - 1]) - 1));
    }
  }
  const Index3 dims = g.dims();
  const int per = slab_slices(dims);
  const int slabs = (dims[2] + per - 1) / per;
  std::vector<std::vector<std::uint8_t>> streams(static_cast<std::size_t>(slabs));
  const std::vector<T> virt(std::size_t(dims[0]), pal.values[0]);
  T* vol = const_cast<T*>(g.data());  // the encoder only reads
  tbb::parallel_for(0, slabs, [&](int s) {
    auto model = std::make_unique<Model>();
    Encoder enc(streams[std::size_t(s)]);
    SlabCoder<false, T, Encoder> sc{vol, dims[0], dims[1], pal, enc, *model, virt.data()};
    sc.slab(s * per, std::min(dims[2], (s + 1) * per), progress);
    enc.finish();
  });
  put_varint(out, std::uint64_t(per));
  for (const auto& st : streams) put_varint(out, st.size());
  for (const auto& st : streams) out.insert(out.end(), st.begin(), st.end());
  return out;
}

}  // namespace

std::vector<std::uint8_t> encode_labels(const Mask& mask, Progress& progress) { return encode_grid(mask, progress); }

std::vector<std::uint8_t> encode_labels(const AnyGrid& volume, Progress& progress) {
  return std::visit(
      [&](const auto& g) -> std::vector<std::uint8_t> {
        using T = typename std::decay_t<decltype(g)>::value_type;
        if constexpr (std::is_floating_point_v<T>) {
          throw InvalidArgument("labels are integers; this volume holds " + std::string(to_string(type_of(volume))));
        } else {
          return encode_grid(g, progress);
        }
      },
      volume);
}

AnyGrid decode_labels(std::span<const std::uint8_t> body, const Geometry& grid, VoxelType type, Progress& progress) {
  check_memory(grid_bytes(grid.dims[0], grid.dims[1], grid.dims[2], voxel_size(type)), "the decompressed label volume");
  AnyGrid out = make_grid(type, grid, false);  // every voxel is decoded, or it throws
  std::visit(
      [&](auto& g) {
        using T = typename std::decay_t<decltype(g)>::value_type;
        if constexpr (std::is_floating_point_v<T>) {
          corrupt("labels of a float type");
        } else {
          std::size_t at = 0;
          const std::uint64_t n = get_varint(body, at);
          if (n == 0 || n > g.size() || n > body.size()) corrupt("a palette larger than its grid or body");
          std::vector<T> values(n);
          std::int64_t prev = 0;
          for (std::uint64_t i = 0; i < n; ++i) {
            const std::uint64_t u = get_varint(body, at);
            std::int64_t v;
            if (i == 0) {
              v = std::int64_t(u >> 1) ^ -std::int64_t(u & 1);
            } else {
              if (u > std::uint64_t(std::numeric_limits<std::int64_t>::max() - prev) - 1) corrupt("a palette value out of range");
              v = prev + std::int64_t(u) + 1;
            }
            if (v < std::int64_t(std::numeric_limits<T>::min()) || v > std::int64_t(std::numeric_limits<T>::max()))
              corrupt("a palette value outside its voxel type");
            values[i] = T(v);
            prev = v;
          }
          const Palette<T> pal = make_palette(std::move(values));
          const int per = int(get_varint(body, at));
          if (per != slab_slices(grid.dims)) corrupt("slabs that do not match its grid");
          const int slabs = (grid.dims[2] + per - 1) / per;
          std::vector<std::size_t> begin(static_cast<std::size_t>(slabs) + 1, 0);
          std::vector<std::uint64_t> len(static_cast<std::size_t>(slabs));
          for (auto& l : len) {
            l = get_varint(body, at);
            if (l > body.size()) corrupt("a slab longer than its body");
          }
          begin[0] = at;
          for (int s = 0; s < slabs; ++s) begin[std::size_t(s) + 1] = begin[std::size_t(s)] + len[std::size_t(s)];
          if (begin.back() != body.size()) corrupt("its slabs do not fill its body");
          const std::vector<T> virt(std::size_t(grid.dims[0]), pal.values[0]);
          tbb::parallel_for(0, slabs, [&](int s) {
            auto model = std::make_unique<Model>();
            Decoder dec(body.subspan(begin[std::size_t(s)], len[std::size_t(s)]));
            SlabCoder<true, T, Decoder> sc{g.data(), grid.dims[0], grid.dims[1], pal, dec, *model, virt.data()};
            sc.slab(s * per, std::min(grid.dims[2], (s + 1) * per), progress);
            if (dec.overrun() || dec.left()) corrupt("a slab's bytes do not match its voxels");
          });
        }
      },
      out);
  return out;
}

}  // namespace voxrig
