#include "local_walk.hpp"

#include <algorithm>
#include <cmath>

#include "hfsd/free_space_detector.hpp"
#include "simd.hpp"

namespace hfsd {
namespace detail {
namespace {

// flat[c] = 1 where pixel c and both its row neighbours are valid and within tol of each
// other's height (the lower level test of the walk), else 0; the row's ends have a neighbour
// only where has_left / has_right say the row goes on.
HFSD_SIMD_CLONES void rowFlatInner(int n, const float* __restrict dist, const float* __restrict zt, float tol,
                                   float* __restrict flat) {
  for (int c = 1; c < n - 1; ++c) {
    const bool ok = (dist[c - 1] >= 0.0F) & (dist[c + 1] >= 0.0F) & (std::abs(zt[c] - zt[c - 1]) <= tol) &
                    (std::abs(zt[c] - zt[c + 1]) <= tol);
    flat[c] = ok ? 1.0F : 0.0F;
  }
}

void rowFlat(int n, const float* dist, const float* zt, float tol, bool has_left, bool has_right, float* flat) {
  rowFlatInner(n, dist, zt, tol, flat);
  const auto edge = [&](int c) {
    const bool left = c > 0 || has_left, right = c < n - 1 || has_right;
    return left && right && dist[c - 1] >= 0.0F && dist[c + 1] >= 0.0F && std::abs(zt[c] - zt[c - 1]) <= tol &&
                   std::abs(zt[c] - zt[c + 1]) <= tol
               ? 1.0F
               : 0.0F;
  };
  flat[0] = edge(0);
  if (n > 1) flat[n - 1] = edge(n - 1);
}

// The portable row: conditions are 0/1 floats combined with max (or) and * (and): selects,
// not branches. `has_run` collects the columns with a tentative run.
HFSD_SIMD_CLONES void localRow(const LocalRule& q, int cols, const float* __restrict dist, const float* __restrict zt,
                               const float* __restrict nz, float* __restrict cz, float* __restrict cd,
                               float* __restrict crun, float* __restrict cbase, float* __restrict cg,
                               const float* __restrict flat, std::uint8_t* __restrict lab,
                               std::uint8_t* __restrict has_run) {
  for (int c = 0; c < cols; ++c) {
    const float d = dist[c];
    const float valid = d >= 0.0F ? 1.0F : 0.0F;
    const float z = zt[c], z_last = cz[c], d_last = cd[c];  // state in locals
    const float dd = std::max(d - d_last, 0.0F);
    // Heights are judged against the column's slope (kSlopeReach), not its last height alone.
    const float g = cg[c];
    const float dz = z - (z_last + g * std::min(dd, kSlopeReach));
    const float adz = std::abs(dz);
    const float n = std::abs(nz[c]);  // NaN: no normal
    const float normal_ok = std::max(n >= q.lnz ? 1.0F : 0.0F, n != n ? 1.0F : 0.0F);
    const float grow = q.slope * dd;
    // Continuity also needs a plausible gradient from the last ground pixel: a wall climbed
    // ring by ring rises with no horizontal progress, however small each rise is.
    // Only a normal that points up excuses the gradient: a missing one (a thin pole, a fence,
    // foliage, a depth jump in the stencil) does not.
    const float up_normal = n >= kWallNormalZ ? 1.0F : 0.0F;  // NaN: no
    const float gradient_ok = std::max(adz <= q.noise + q.gradient * dd ? 1.0F : 0.0F, up_normal);
    const float a = (adz <= q.tight + std::min(kTightSlope * dd, kTightCap) ? 1.0F : 0.0F) * gradient_ok;
    // Rule (b) is asymmetric: ground falls away (downhill, a lower road beyond an occlusion)
    // more often than it rises, and what rises is what obstacles do.
    const float sink = q.down * dd;
    const float b =
        (dz <= q.tol + grow ? 1.0F : 0.0F) * (dz >= -(q.tol + sink) ? 1.0F : 0.0F) * normal_ok * gradient_ok;
    const float st = (adz <= q.step + grow ? 1.0F : 0.0F) * (n >= q.snz ? 1.0F : 0.0F);
    // Far below the column's ground: a reflection (invalid), unless the pixel lies on a surface
    // facing up, level with its row neighbours: a lower level, such as the yard beyond a
    // dock's edge or the road beyond a crest, is ground, and the walk goes on from it. (A
    // reflection is a pixel or a few among the floor's: not level with them.)
    const float deep = dz < -(q.refl + grow) ? q.refl_on : 0.0F;
    const float lower = deep * (n >= q.snz ? 1.0F : 0.0F) * flat[c];
    const float ground = valid * std::max(std::max(a, std::max(b, st)), lower);
    const float below = deep * (1.0F - lower);
    // Blends with 0/1 weights (exact: every value is finite): GCC if-converts only a few
    // selects per loop, arithmetic keeps the loop vectorised.
    cz[c] = ground * z + (1.0F - ground) * z_last;
    cd[c] = ground * d + (1.0F - ground) * d_last;
    // The slope follows what rules (a) and (b) accept, far enough on (not a step's jump), on
    // a surface facing up (an object's side or a missing normal bends nothing).
    const float follows = valid * std::max(a, b) * (dd >= kSlopeMinRun ? 1.0F : 0.0F) * (n >= q.snz ? 1.0F : 0.0F);
    const float rise = std::min(std::max((z - z_last) / std::max(dd, kSlopeMinRun), -kSlopeCap), kSlopeCap);
    cg[c] = follows * (kSlopeKeep * g + (1.0F - kSlopeKeep) * rise) + (1.0F - follows) * g;
    // A jump up that only a loose rule accepted (the step rule, or a tolerance grown over a
    // gap behind an occlusion) opens a tentative run of ground on the new surface; a jump
    // back down closes it. classifyLocal keeps a run only when it extends far enough to be
    // ground (a sidewalk, the floor behind a rack), not the top of a pallet or a wall foot.
    const float loose = ground * (1.0F - a);
    const float up = loose * (dz > q.tol ? 1.0F : 0.0F);
    const float down = loose * (dz < -q.tol ? 1.0F : 0.0F);
    const float was_open = crun[c];
    const float run = up + (1.0F - up) * (1.0F - down) * was_open;
    crun[c] = run;
    // A step down back to the height the run started from closes it as an object on the
    // floor (a pallet, a box), however long its top.
    const float base = up * z_last + (1.0F - up) * cbase[c];
    cbase[c] = base;
    const float back = down * was_open * (std::abs(z - base) <= q.tol ? 1.0F : 0.0F);
    const float obstacle = valid * (1.0F - ground) * (1.0F - below);
    // kInvalid = 0, kGround = 1, kObstacle = 2, kTentative = 3, kBackDown = 4
    const std::int32_t l = static_cast<std::int32_t>(ground * (1.0F + 2.0F * run + 3.0F * back) + obstacle * 2.0F);
    lab[c] = static_cast<std::uint8_t>(l);
    has_run[c] |= static_cast<std::uint8_t>((l + 1) >> 2);  // 1 for kTentative and kBackDown
  }
}

// The upward sweep of the step runs on a labelled row: each column's open run collects its
// extent and is decided where it ends, the pixel ending it marked with the decision.
HFSD_SIMD_CLONES void runsUpRow(int n, float min_length, const float* __restrict dist, std::uint8_t* __restrict lab,
                                std::uint8_t* __restrict open, float* __restrict lo, float* __restrict hi) {
  for (int c = 0; c < n; ++c) {
    const std::uint8_t l = lab[c];
    const bool tentative = l == kTentative, back = l == kBackDown;
    const bool was_open = open[c] != 0;
    // A run ends at ground; ended by a step back down to where it started, it is an object
    // unless longer than any object on the floor (a sidewalk between two roads).
    const bool closing = ((l == kGround) | back) & was_open;
    const float extent = hi[c] - lo[c];
    const bool to_ground = (extent >= min_length) & !(back & (extent < kObjectMaxLength));
    const float d = dist[c];
    lo[c] = tentative ? (was_open ? std::min(lo[c], d) : d) : lo[c];
    hi[c] = tentative ? (was_open ? std::max(hi[c], d) : d) : hi[c];
    open[c] = static_cast<std::uint8_t>(tentative | (was_open & !closing));
    lab[c] = closing ? (to_ground ? kCloseToGround : kCloseToObstacle) : back ? static_cast<std::uint8_t>(kGround) : l;
  }
}

HFSD_SIMD_CLONES void tentativeToGround(int n, std::uint8_t* __restrict lab) {
  for (int c = 0; c < n; ++c) {
    lab[c] = lab[c] == kTentative || lab[c] == kBackDown ? static_cast<std::uint8_t>(kGround) : lab[c];
  }
}

#if defined(HFSD_AVX512)
// The same row on AVX-512 mask registers, 16 columns a step: each condition is one compare
// into a mask, "and" is a masked compare, selects are blends. The portable loop spends many
// of its instructions turning conditions into 0/1 floats and back (GCC's AVX-512 clone: about
// 140 per 16 columns; this one: about 100, and the walk takes 25 % less time). Every float
// operation is the portable loop's, in its order (std::max(a, b) is max_ps(b, a) and
// std::min(a, b) is min_ps(b, a), as they treat NaN alike), and blends stand for its
// 0/1-weighted sums, which are exact for finite values.
HFSD_AVX512_TARGET void walkRowAvx512(const LocalRule& q, int n, const float* __restrict dist,
                                      const float* __restrict zt, const float* __restrict nz, bool has_left,
                                      bool has_right, const ColumnState& s, float min_length,
                                      std::uint8_t* __restrict lab) {
  // The state's arrays in locals: nothing they point at changes another.
  float* __restrict s_z = s.z;
  float* __restrict s_d = s.d;
  float* __restrict s_run = s.run;
  float* __restrict s_base = s.base;
  float* __restrict s_lo = s.lo;
  float* __restrict s_hi = s.hi;
  float* __restrict s_g = s.g;
  std::uint8_t* __restrict s_has_run = s.has_run;
  std::uint8_t* __restrict s_open = s.open;
  const __m512 zero = _mm512_setzero_ps();
  const __m512 one = _mm512_set1_ps(1.0F);
  const __m512 abs_bits = _mm512_castsi512_ps(_mm512_set1_epi32(0x7fffffff));
  const __m512 sign_bit = _mm512_castsi512_ps(_mm512_set1_epi32(static_cast<int>(0x80000000U)));
  const __m512 lnz = _mm512_set1_ps(q.lnz), snz = _mm512_set1_ps(q.snz), wall = _mm512_set1_ps(kWallNormalZ);
  const __m512 slope = _mm512_set1_ps(q.slope), noise = _mm512_set1_ps(q.noise), grad = _mm512_set1_ps(q.gradient);
  const __m512 down = _mm512_set1_ps(q.down);
  const __m512 tight = _mm512_set1_ps(q.tight), tslope = _mm512_set1_ps(kTightSlope), tcap = _mm512_set1_ps(kTightCap);
  const __m512 tol = _mm512_set1_ps(q.tol), neg_tol = _mm512_set1_ps(-q.tol), step = _mm512_set1_ps(q.step);
  const __m512 refl = _mm512_set1_ps(q.refl);
  const __m512 reach = _mm512_set1_ps(kSlopeReach), min_run = _mm512_set1_ps(kSlopeMinRun);
  const __m512 cap = _mm512_set1_ps(kSlopeCap), neg_cap = _mm512_set1_ps(-kSlopeCap);
  const __m512 keep = _mm512_set1_ps(kSlopeKeep), renew = _mm512_set1_ps(1.0F - kSlopeKeep);
  const __mmask16 refl_on = q.refl_on != 0.0F ? 0xFFFF : 0;
  const bool runs = min_length > 0.0F;
  const __m512 min_len = _mm512_set1_ps(min_length), obj_len = _mm512_set1_ps(kObjectMaxLength);
  const __m128i b1 = _mm_set1_epi8(1), b2 = _mm_set1_epi8(2), b3 = _mm_set1_epi8(3), b4 = _mm_set1_epi8(4);
  const __m128i b5 = _mm_set1_epi8(static_cast<char>(kCloseToGround));
  const __m128i b6 = _mm_set1_epi8(static_cast<char>(kCloseToObstacle));
  for (int c = 0; c < n; c += 16) {
    const __mmask16 m = firstLanes(n - c);
    const __m512 d = _mm512_maskz_loadu_ps(m, dist + c);
    const __mmask16 valid = _mm512_mask_cmp_ps_mask(m, d, zero, _CMP_GE_OQ);
    if (valid == 0) {  // no return here (sky, a window): kInvalid, and no column's state changes
      _mm_mask_storeu_epi8(lab + c, m, _mm_setzero_si128());
      continue;
    }
    const __m512 z = _mm512_maskz_loadu_ps(m, zt + c);
    const __m512 z_last = _mm512_maskz_loadu_ps(m, s_z + c);
    const __m512 d_last = _mm512_maskz_loadu_ps(m, s_d + c);
    const __m512 dd = maxPs(zero, _mm512_sub_ps(d, d_last));
    const __m512 g = _mm512_maskz_loadu_ps(m, s_g + c);
    const __m512 dz = _mm512_sub_ps(z, _mm512_add_ps(z_last, _mm512_mul_ps(g, minPs(reach, dd))));
    const __m512 adz = _mm512_and_ps(dz, abs_bits);
    const __m512 nabs = _mm512_and_ps(_mm512_maskz_loadu_ps(m, nz + c), abs_bits);
    const __mmask16 normal_ok = _mm512_cmp_ps_mask(nabs, lnz, _CMP_NLT_UQ);  // n >= lnz, or NaN
    const __m512 grow = _mm512_mul_ps(slope, dd);
    const __mmask16 up_normal = _mm512_cmp_ps_mask(nabs, wall, _CMP_GE_OQ);  // NaN: no
    const __mmask16 gradient_ok = static_cast<__mmask16>(
        _mm512_cmp_ps_mask(adz, _mm512_add_ps(noise, _mm512_mul_ps(grad, dd)), _CMP_LE_OQ) | up_normal);
    const __m512 tight_tol = _mm512_add_ps(tight, minPs(tcap, _mm512_mul_ps(tslope, dd)));
    const __mmask16 a = _mm512_mask_cmp_ps_mask(gradient_ok, adz, tight_tol, _CMP_LE_OQ);
    const __m512 sink = _mm512_mul_ps(down, dd);
    const __m512 b_low = _mm512_xor_ps(_mm512_add_ps(tol, sink), sign_bit);  // -(tol + sink)
    const __mmask16 b_in =
        _mm512_mask_cmp_ps_mask(_mm512_cmp_ps_mask(dz, _mm512_add_ps(tol, grow), _CMP_LE_OQ), dz, b_low, _CMP_GE_OQ);
    const __mmask16 b = static_cast<__mmask16>(normal_ok & gradient_ok & b_in);
    const __mmask16 st =
        _mm512_mask_cmp_ps_mask(_mm512_cmp_ps_mask(nabs, snz, _CMP_GE_OQ), adz, _mm512_add_ps(step, grow), _CMP_LE_OQ);
    const __m512 below_at = _mm512_xor_ps(_mm512_add_ps(refl, grow), sign_bit);  // -(refl + grow)
    const __mmask16 deep = _mm512_mask_cmp_ps_mask(refl_on, dz, below_at, _CMP_LT_OQ);
    // rowFlat's test, here only where a pixel lies deep and faces up (seldom): a side the row
    // does not have reads as an invalid neighbour (distance -1), as there.
    __mmask16 lower = 0;
    const __mmask16 deep_up = _mm512_mask_cmp_ps_mask(deep, nabs, snz, _CMP_GE_OQ);
    if (deep_up != 0) {
      const int lanes = std::min(16, n - c);
      const __mmask16 lm = c == 0 && !has_left ? static_cast<__mmask16>(m & ~1U) : m;
      const __mmask16 rm = c + lanes == n && !has_right ? static_cast<__mmask16>(m & ~(1U << (lanes - 1))) : m;
      const __m512 none = _mm512_set1_ps(-1.0F);
      const __m512 dl = _mm512_mask_loadu_ps(none, lm, dist + c - 1), dr = _mm512_mask_loadu_ps(none, rm, dist + c + 1);
      const __m512 zl = _mm512_maskz_loadu_ps(lm, zt + c - 1), zr = _mm512_maskz_loadu_ps(rm, zt + c + 1);
      const __mmask16 sides =
          static_cast<__mmask16>(_mm512_cmp_ps_mask(dl, zero, _CMP_GE_OQ) & _mm512_cmp_ps_mask(dr, zero, _CMP_GE_OQ));
      const __mmask16 level_l = _mm512_cmp_ps_mask(_mm512_and_ps(_mm512_sub_ps(z, zl), abs_bits), tol, _CMP_LE_OQ);
      const __mmask16 level_r = _mm512_cmp_ps_mask(_mm512_and_ps(_mm512_sub_ps(z, zr), abs_bits), tol, _CMP_LE_OQ);
      lower = static_cast<__mmask16>(deep_up & sides & level_l & level_r);
    }
    const __mmask16 ground = static_cast<__mmask16>(valid & (a | b | st | lower));
    const __mmask16 below = static_cast<__mmask16>(deep & ~lower);
    _mm512_mask_storeu_ps(s_z + c, m, _mm512_mask_blend_ps(ground, z_last, z));
    _mm512_mask_storeu_ps(s_d + c, m, _mm512_mask_blend_ps(ground, d_last, d));
    // The slope's 0/1-weighted update as the portable loop's sums (exact for finite values,
    // the same zero signs).
    const __m512 follows = _mm512_maskz_mov_ps(
        _mm512_mask_cmp_ps_mask(static_cast<__mmask16>(valid & (a | b) & _mm512_cmp_ps_mask(nabs, snz, _CMP_GE_OQ)), dd,
                                min_run, _CMP_GE_OQ),
        one);
    const __m512 rise = minPs(cap, maxPs(neg_cap, _mm512_div_ps(_mm512_sub_ps(z, z_last), maxPs(min_run, dd))));
    const __m512 g_new = _mm512_add_ps(_mm512_mul_ps(keep, g), _mm512_mul_ps(renew, rise));
    _mm512_mask_storeu_ps(s_g + c, m,
                          _mm512_add_ps(_mm512_mul_ps(follows, g_new), _mm512_mul_ps(_mm512_sub_ps(one, follows), g)));
    const __mmask16 loose = static_cast<__mmask16>(ground & ~a);
    const __mmask16 up = _mm512_mask_cmp_ps_mask(loose, dz, tol, _CMP_GT_OQ);
    const __mmask16 down = _mm512_mask_cmp_ps_mask(loose, dz, neg_tol, _CMP_LT_OQ);
    const __mmask16 was_open = _mm512_mask_cmp_ps_mask(m, _mm512_maskz_loadu_ps(m, s_run + c), zero, _CMP_NEQ_UQ);
    const __mmask16 run = static_cast<__mmask16>(up | (~down & was_open));
    _mm512_mask_storeu_ps(s_run + c, m, _mm512_maskz_mov_ps(run, one));
    const __m512 base = _mm512_mask_blend_ps(up, _mm512_maskz_loadu_ps(m, s_base + c), z_last);
    _mm512_mask_storeu_ps(s_base + c, m, base);
    const __m512 from_base = _mm512_and_ps(_mm512_sub_ps(z, base), abs_bits);
    const __mmask16 back = _mm512_mask_cmp_ps_mask(static_cast<__mmask16>(down & was_open), from_base, tol, _CMP_LE_OQ);
    const __mmask16 obstacle = static_cast<__mmask16>(valid & ~ground & ~below);
    // ground * (1 + 2 run + 3 back) + 2 obstacle, in bytes
    __m128i l = _mm_maskz_mov_epi8(obstacle, b2);
    l = _mm_mask_mov_epi8(l, ground, b1);
    l = _mm_mask_add_epi8(l, static_cast<__mmask16>(ground & run), l, b2);
    l = _mm_mask_add_epi8(l, static_cast<__mmask16>(ground & back), l, b3);
    const __mmask16 tentative = _mm_cmpge_epu8_mask(l, b3);  // (l + 1) >> 2 is 1 for l in [3, 6]
    const __m128i had = _mm_maskz_loadu_epi8(m, s_has_run + c);
    _mm_mask_storeu_epi8(s_has_run + c, m, _mm_or_si128(had, _mm_maskz_mov_epi8(tentative, b1)));
    const __mmask16 is_tentative = _mm_cmpeq_epi8_mask(l, b3), is_back = _mm_cmpeq_epi8_mask(l, b4);
    const __mmask16 open = runs ? _mm_test_epi8_mask(_mm_maskz_loadu_epi8(m, s_open + c), _mm_set1_epi8(-1)) : 0;
    if (runs && (open | is_tentative | is_back) != 0) {  // runsUpRow; without open runs or
                                                         // tentative pixels it changes nothing
      const __mmask16 closing = static_cast<__mmask16>((_mm_cmpeq_epi8_mask(l, b1) | is_back) & open);
      const __m512 lo = _mm512_maskz_loadu_ps(m, s_lo + c), hi = _mm512_maskz_loadu_ps(m, s_hi + c);
      const __m512 extent = _mm512_sub_ps(hi, lo);
      const __mmask16 object_sized = static_cast<__mmask16>(is_back & _mm512_cmp_ps_mask(extent, obj_len, _CMP_LT_OQ));
      const __mmask16 to_ground =
          static_cast<__mmask16>(_mm512_cmp_ps_mask(extent, min_len, _CMP_GE_OQ) & ~object_sized);
      const __mmask16 grows = static_cast<__mmask16>(is_tentative & open);
      _mm512_mask_storeu_ps(s_lo + c, is_tentative, _mm512_mask_blend_ps(grows, d, minPs(d, lo)));
      _mm512_mask_storeu_ps(s_hi + c, is_tentative, _mm512_mask_blend_ps(grows, d, maxPs(d, hi)));
      const __mmask16 stays_open = static_cast<__mmask16>(is_tentative | (open & ~closing));
      _mm_mask_storeu_epi8(s_open + c, m, _mm_maskz_mov_epi8(stays_open, b1));
      l = _mm_mask_mov_epi8(l, is_back, b1);
      l = _mm_mask_mov_epi8(l, closing, _mm_mask_blend_epi8(to_ground, b6, b5));
    } else if (!runs) {
      l = _mm_mask_mov_epi8(l, static_cast<__mmask16>(is_tentative | is_back), b1);
    }
    _mm_mask_storeu_epi8(lab + c, m, l);
  }
}
#endif

}  // namespace

void walkRow(const LocalRule& q, int n, const float* dist, const float* zt, const float* nz, bool has_left,
             bool has_right, const ColumnState& s, float min_step_surface, std::uint8_t* lab, SimdPath path) {
  if (n <= 0) return;
#if defined(HFSD_AVX512)
  if (path == SimdPath::Fastest && haveAvx512()) {
    walkRowAvx512(q, n, dist, zt, nz, has_left, has_right, s, min_step_surface, lab);
    return;
  }
#endif
  (void)path;
  rowFlat(n, dist, zt, q.tol, has_left, has_right, s.flat);
  localRow(q, n, dist, zt, nz, s.z, s.d, s.run, s.base, s.g, s.flat, lab, s.has_run);
  if (min_step_surface > 0.0F) {
    runsUpRow(n, min_step_surface, dist, lab, s.open, s.lo, s.hi);
  } else {
    tentativeToGround(n, lab);
  }
}

}  // namespace detail
}  // namespace hfsd
