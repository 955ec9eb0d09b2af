#include "voxrig/skeleton/thinness.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <string>

#include "voxrig/core/error.hpp"

namespace voxrig {

void SkeletonOptions::validate() const {
  if (!std::isfinite(thinness) || thinness < 0 || thinness >= kMaxThinness)
    throw InvalidArgument("thinness " + std::to_string(thinness) +
                          " is outside [0, 106/26 = 4.0769): TP >= 106/26 leaves no skeleton");
}

namespace {

// Sum of the 3 values x-1, x, x+1 of a row.
inline int sum3(const std::uint16_t* r, int x) { return int(r[x - 1]) + r[x] + r[x + 1]; }

// Local CMB test on the stored box (x,y,z stored coordinates, interior).
bool cmb_at(const ChamferField& f, int x, int y, int z) {
  const std::uint16_t* d = f.d.data();
  const std::size_t p = f.index(x, y, z);
  const int dp = d[p];
  const int base = dp == 3 ? 1 : dp;  // Remy & Thiel: radius 3 is equivalent to radius 1
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int l1 = std::abs(dx) + std::abs(dy) + std::abs(dz);
        if (l1 == 0) continue;
        const int dq = d[f.index(x + dx, y + dy, z + dz)];
        if (dq >= base + 2 + l1) return false;
      }
  return true;
}

}  // namespace

bool is_cmb(const ChamferField& f, int i, int j, int k) {
  const int x = i - f.offset[0], y = j - f.offset[1], z = k - f.offset[2];
  if (x < 1 || y < 1 || z < 1 || x >= f.dims[0] - 1 || y >= f.dims[1] - 1 || z >= f.dims[2] - 1)
    return false;
  if (f.d[f.index(x, y, z)] == 0) return false;
  return cmb_at(f, x, y, z);
}

Skeleton extract_skeleton(const ChamferField& f, const SkeletonOptions& opt, Progress& progress) {
  opt.validate();
  Skeleton s;
  s.grid = f.grid;
  s.thinness = opt.thinness;
  s.lossless = opt.lossless;
  if (f.d.empty()) return s;
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  const double limit = 26.0 * opt.thinness;
  std::vector<std::vector<SkeletalVoxel>> per_slice(static_cast<std::size_t>(Z));
  std::vector<std::size_t> objects(static_cast<std::size_t>(Z), 0), tp_count(static_cast<std::size_t>(Z), 0),
      cmb_count(static_cast<std::size_t>(Z), 0);
  tbb::parallel_for(tbb::blocked_range<int>(1, Z - 1, 2), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    std::vector<int> score(static_cast<std::size_t>(X));
    for (int z = r.begin(); z < r.end(); ++z) {
      auto& out = per_slice[std::size_t(z)];
      for (int y = 1; y < Y - 1; ++y) {
        const std::uint16_t* c = &f.d[f.index(0, y, z)];
        // Rows of the 3x3 neighbourhood in y and z.
        const std::uint16_t* rows[9];
        int n = 0;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy) rows[n++] = &f.d[f.index(0, y + dy, z + dz)];
        bool any = false;
        for (int x = 1; x < X - 1; ++x) any |= c[x] != 0;
        if (!any) continue;
        for (int x = 1; x < X - 1; ++x) {
          int sum = 0;
          for (int q = 0; q < 9; ++q) sum += sum3(rows[q], x);
          score[std::size_t(x)] = 27 * int(c[x]) - sum;  // 26*DT - sum over the 26 neighbours
        }
        for (int x = 1; x < X - 1; ++x) {
          if (c[x] == 0) continue;
          ++objects[std::size_t(z)];
          const int sc = score[std::size_t(x)];
          const bool tp = double(sc) > limit;
          const bool cmb = opt.lossless && cmb_at(f, x, y, z);
          tp_count[std::size_t(z)] += tp;
          cmb_count[std::size_t(z)] += cmb;
          if (tp || cmb)
            out.push_back({{x + f.offset[0], y + f.offset[1], z + f.offset[2]}, c[x], sc, cmb});
        }
      }
    }
    progress.update("skeleton", double(r.end()) / Z);
  });
  std::size_t total = 0;
  for (int z = 0; z < Z; ++z) {
    total += per_slice[std::size_t(z)].size();
    s.object_voxels += objects[std::size_t(z)];
    s.thinness_voxels += tp_count[std::size_t(z)];
    s.cmb_voxels += cmb_count[std::size_t(z)];
  }
  s.voxels.reserve(total);
  for (auto& v : per_slice) s.voxels.insert(s.voxels.end(), v.begin(), v.end());
  return s;
}

Skeleton extract_skeleton(const Mask& mask, const SkeletonOptions& opt, Progress& progress) {
  opt.validate();
  const ChamferField f = chamfer345_field(mask, {.method = opt.method}, progress);
  return extract_skeleton(f, opt, progress);
}

Grid<std::int32_t> thinness_score(const ChamferField& f) {
  Grid<std::int32_t> out(f.grid, 0);
  if (f.d.empty()) return out;
  for (int z = 1; z < f.dims[2] - 1; ++z)
    for (int y = 1; y < f.dims[1] - 1; ++y)
      for (int x = 1; x < f.dims[0] - 1; ++x) {
        const int c = f.d[f.index(x, y, z)];
        if (c == 0) continue;
        int sum = 0;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy) sum += sum3(&f.d[f.index(0, y + dy, z + dz)], x);
        out(x + f.offset[0], y + f.offset[1], z + f.offset[2]) = 27 * c - sum;
      }
  return out;
}

}  // namespace voxrig
