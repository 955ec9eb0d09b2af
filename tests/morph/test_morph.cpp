#include <gtest/gtest.h>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/morph/morph.hpp"
#include "voxrig/regrow/reconstruct.hpp"

using namespace voxrig;

namespace {

Mask ellipsoid(Index3 dims, Vec3 c, Vec3 r) {
  Mask m(fixtures::dims(dims[0], dims[1], dims[2]));
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) m(i, j, k) = (Vec3(i, j, k) - c).cwiseQuotient(r).squaredNorm() < 1;
  return m;
}

MorphPairing pairing(const Mask& a, const Mask& b, bool lossless, const std::vector<std::array<int, 2>>& user = {}) {
  const SkeletonOptions so{.lossless = lossless};
  return pair_nodes(build_skeleton_tree(extract_skeleton(a, so)), build_skeleton_tree(extract_skeleton(b, so)), a, b, user);
}

bool same(const Mask& a, const Mask& b) { return std::equal(a.data(), a.data() + a.size(), b.data()); }

}  // namespace

TEST(Morph, LosslessEndsAreExactlyAAndB) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const Mask a = fixtures::random_mask(30, 26, 24, seed, 0.6, 2);
    const Mask b = fixtures::random_mask(30, 26, 24, seed + 100, 0.6, 2);
    const MorphPairing p = pairing(a, b, true);
    EXPECT_TRUE(same(morph_frame(p, 0), a)) << seed;
    EXPECT_TRUE(same(morph_frame(p, 1), b)) << seed;
    // Every node of both sides is in some pair.
    std::vector<bool> ia(p.a.nodes.size()), ib(p.b.nodes.size());
    for (const auto& [x, y] : p.pairs) ia[std::size_t(x)] = ib[std::size_t(y)] = true;
    EXPECT_TRUE(std::all_of(ia.begin(), ia.end(), [](bool v) { return v; }));
    EXPECT_TRUE(std::all_of(ib.begin(), ib.end(), [](bool v) { return v; }));
  }
}

TEST(Morph, BallToEllipsoidStaysOneObjectAndChangesLessPerFrameThanAToB) {
  const Mask ball = ellipsoid({64, 48, 48}, Vec3(32, 24, 24), Vec3(14, 14, 14));
  const Mask ell = ellipsoid({64, 48, 48}, Vec3(32, 24, 24), Vec3(26, 10, 12));
  const double dice_ab = compare(ball, ell).dice;
  for (const bool lossless : {true, false}) {
    const MorphPairing p = pairing(ball, ell, lossless);
    Mask prev = morph_frame(p, 0);
    for (int f = 1; f < 12; ++f) {
      const Mask m = morph_frame(p, f / 11.0);
      EXPECT_GE(compare(prev, m).dice, dice_ab) << f << (lossless ? " lossless" : " lossy");
      EXPECT_EQ(count_components(m), 1u) << f;
      prev = m;
    }
  }
}

TEST(Morph, AVolumeMorphedIntoItselfNeverChanges) {
  const Mask m = generate_ellipsoid();
  const MorphPairing p = pairing(m, m, false);
  ASSERT_EQ(p.pairs.size(), p.a.nodes.size());
  for (const auto& [x, y] : p.pairs) EXPECT_EQ(x, y);
  const Mask rest = reconstruct(p.a);
  for (const double t : {0.0, 0.3, 0.5, 1.0}) EXPECT_TRUE(same(morph_frame(p, t), rest)) << t;
}

TEST(Morph, UserPairsAreKeptAndCheckedAndGridsMustMatch) {
  const Mask a = ellipsoid({40, 32, 32}, Vec3(20, 16, 16), Vec3(10, 8, 8));
  const Mask b = ellipsoid({40, 32, 32}, Vec3(22, 16, 16), Vec3(12, 7, 7));
  const MorphPairing plain = pairing(a, b, false);
  const int last_b = int(plain.b.nodes.size()) - 1;
  const MorphPairing p = pairing(a, b, false, {{0, last_b}});
  EXPECT_EQ(p.user_pairs, 1u);
  EXPECT_TRUE(std::find(p.pairs.begin(), p.pairs.end(), std::array<int, 2>{0, last_b}) != p.pairs.end());
  EXPECT_THROW(pairing(a, b, false, {{0, last_b + 1000}}), InvalidData);
  EXPECT_THROW(pairing(a, b, false, {{-1, 0}}), InvalidData);
  Mask other = b;
  other.geometry().spacing = {1, 1, 2};
  EXPECT_THROW(pairing(a, other, false), InvalidData);
  EXPECT_THROW(morph_frame(p, 1.5), InvalidArgument);
}

TEST(Morph, AShiftedCopyPairsEveryNodeWithItsOwnImage) {
  const Mask a = fixtures::random_mask(40, 30, 30, 7, 0.6, 2);
  Mask b(a.geometry());
  for (int k = 0; k < a.nz(); ++k)
    for (int j = 0; j < a.ny(); ++j)
      for (int i = 0; i + 3 < a.nx(); ++i) b(i + 3, j, k) = a(i, j, k);
  Mask a_cut = a;  // the part that stays in the grid after the shift
  for (int k = 0; k < a.nz(); ++k)
    for (int j = 0; j < a.ny(); ++j)
      for (int i = a.nx() - 3; i < a.nx(); ++i) a_cut(i, j, k) = 0;
  const MorphPairing p = pairing(a_cut, b, true);
  ASSERT_EQ(p.a.nodes.size(), p.b.nodes.size());
  for (const auto& [x, y] : p.pairs) {
    EXPECT_EQ(p.b.nodes[std::size_t(y)].position, p.a.nodes[std::size_t(x)].position + Vec3(3, 0, 0));
  }
  EXPECT_EQ(p.pairs.size(), p.a.nodes.size());
}
