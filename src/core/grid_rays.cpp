#include "grid_rays.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace hfsd {
namespace detail {

namespace {

constexpr std::size_t kBlock = 512;  // raw segments set up at once (their walks stay in L1)
constexpr std::size_t kQueueCap = kBlock + 16;
constexpr float kClipEps = 1e-4F;  // the clip stays this far inside the far borders
// Lanes idle before the walk takes new segments (each refill: 9 loads and expands). 14 of 16
// (OS0-128 hall rays by turns: 8 lanes 0.258 ms, 12 0.245 ms, 14 0.243 ms; 4 lanes 0.29 ms).
constexpr int kRefill = 14;

}  // namespace

void traceSegment(float u0, float v0, float u1, float v1, int width, int height, std::uint8_t* mark) {
  const float W = static_cast<float>(width), H = static_cast<float>(height);
  // Liang-Barsky clip to [0, W) x [0, H) (a hair inside, so the last cell index stays valid).
  const float du = u1 - u0, dv = v1 - v0;
  float t0 = 0.0F, t1 = 1.0F;
  const auto clip = [&](float p, float q) {  // p t <= q
    if (p == 0.0F) return q >= 0.0F;
    const float t = q / p;
    if (p < 0.0F) {
      if (t > t1) return false;
      t0 = std::max(t0, t);
    } else {
      if (t < t0) return false;
      t1 = std::min(t1, t);
    }
    return true;
  };
  const bool inside = u0 >= 0.0F && v0 >= 0.0F && u0 < W && v0 < H && u1 >= 0.0F && v1 >= 0.0F && u1 < W && v1 < H;
  if (!inside) {
    if (!clip(-du, u0) || !clip(du, W - kClipEps - u0) || !clip(-dv, v0) || !clip(dv, H - kClipEps - v0)) return;
    if (t0 > t1) return;
  }
  const float su = u0 + t0 * du, sv = v0 + t0 * dv, eu = u0 + t1 * du, ev = v0 + t1 * dv;
  int iu = std::clamp(static_cast<int>(su), 0, width - 1), iv = std::clamp(static_cast<int>(sv), 0, height - 1);
  const int ju = std::clamp(static_cast<int>(eu), 0, width - 1), jv = std::clamp(static_cast<int>(ev), 0, height - 1);
  // Grid traversal: one step per crossed cell border, |ju - iu| + |jv - iv| steps in all; a
  // step never goes past the end cell's column or row, so the walk stays inside the grid.
  const std::ptrdiff_t w = width;
  std::uint8_t* p = mark + static_cast<std::ptrdiff_t>(iv) * w + iu;
  *p = 1;
  const int step_u = ju > iu ? 1 : -1, step_v = jv > iv ? 1 : -1;
  const float inf = std::numeric_limits<float>::infinity();
  const float adu = std::abs(du), adv = std::abs(dv);
  const float delta_u = adu > 0.0F ? 1.0F / adu : inf, delta_v = adv > 0.0F ? 1.0F / adv : inf;
  float next_u =
      adu > 0.0F ? (step_u > 0 ? (static_cast<float>(iu) + 1.0F - su) : (su - static_cast<float>(iu))) / adu : inf;
  float next_v =
      adv > 0.0F ? (step_v > 0 ? (static_cast<float>(iv) + 1.0F - sv) : (sv - static_cast<float>(iv))) / adv : inf;
  int left_u = std::abs(ju - iu), left_v = std::abs(jv - iv);
  while (left_u + left_v > 0) {
    if (left_v == 0 || (left_u > 0 && next_u < next_v)) {
      p += step_u;
      next_u += delta_u;
      --left_u;
    } else {
      p += step_v * w;
      next_v += delta_v;
      --left_v;
    }
    *p = 1;
  }
}

bool RayCaster::hasAvx512() {
#ifdef HFSD_AVX512
  return haveAvx512();
#else
  return false;
#endif
}

void RayCaster::reset(int width, int height, std::uint8_t* mark, SimdPath path) {
  width_ = width;
  height_ = height;
  mark_ = mark;
  vector_ = path == SimdPath::Fastest && hasAvx512();
  queued_ = ready_ = 0;
  ms_ = 0.0;
  // raw queue: kBlock + 16 (a row's compress stops before its 16 stores would pass that);
  // walks: 32 more, for full 16-lane stores and loads past the last one
  for (std::vector<float>* v : {&qu0_, &qv0_, &qu1_, &qv1_}) {
    if (v->size() < kQueueCap) v->resize(kQueueCap);
  }
  for (std::vector<float>* v : {&snext_u_, &snext_v_, &sdelta_u_, &sdelta_v_}) {
    if (v->size() < kQueueCap + 32) v->resize(kQueueCap + 32);
  }
  for (std::vector<std::int32_t>* v : {&sp_, &sstep_u_, &sstep_v_, &sleft_u_, &sleft_v_}) {
    if (v->size() < kQueueCap + 32) v->resize(kQueueCap + 32);
  }
  const std::int32_t spare = width * height;
  for (int k = 0; k < 16; ++k) {
    lp_[k] = spare;
    lstep_u_[k] = lstep_v_[k] = lleft_u_[k] = lleft_v_[k] = 0;
    lnext_u_[k] = lnext_v_[k] = ldelta_u_[k] = ldelta_v_[k] = 0.0F;
  }
}

#ifdef HFSD_AVX512

namespace {

// To cell units: (x - o) * inv (kMetric), else x as it is.
struct ToCells {
  float ox = 0.0F, oy = 0.0F, inv = 1.0F;
};
template <bool kMetric>
HFSD_AVX512_TARGET inline __m512 cells16(__m512 x, float o, float inv) {
  if (!kMetric) return x;
  return _mm512_mul_ps(_mm512_sub_ps(x, _mm512_set1_ps(o)), _mm512_set1_ps(inv));
}

template <bool kMetric>
HFSD_AVX512_TARGET std::size_t compressRow(int n, const std::int32_t* take, const float* u0, const float* v0,
                                           const float* u1, const float* v1, const ToCells& tc, float* qu0, float* qv0,
                                           float* qu1, float* qv1, std::size_t at, std::size_t cap,
                                           std::size_t* next_col) {
  int c = static_cast<int>(*next_col);
  for (; c < n; c += 16) {
    if (at + 16 > cap) break;  // the caller sets the queued segments up and comes back
    const __mmask16 in = firstLanes(n - c);
    const __m512i t = _mm512_maskz_loadu_epi32(in, take + c);
    const __mmask16 m = _mm512_test_epi32_mask(t, t);
    if (m == 0) continue;
    const __m512 a = cells16<kMetric>(_mm512_maskz_loadu_ps(in, u0 + c), tc.ox, tc.inv);
    const __m512 b = cells16<kMetric>(_mm512_maskz_loadu_ps(in, v0 + c), tc.oy, tc.inv);
    const __m512 e = cells16<kMetric>(_mm512_maskz_loadu_ps(in, u1 + c), tc.ox, tc.inv);
    const __m512 f = cells16<kMetric>(_mm512_maskz_loadu_ps(in, v1 + c), tc.oy, tc.inv);
    _mm512_storeu_ps(qu0 + at, _mm512_maskz_compress_ps(m, a));
    _mm512_storeu_ps(qv0 + at, _mm512_maskz_compress_ps(m, b));
    _mm512_storeu_ps(qu1 + at, _mm512_maskz_compress_ps(m, e));
    _mm512_storeu_ps(qv1 + at, _mm512_maskz_compress_ps(m, f));
    at += static_cast<std::size_t>(__builtin_popcount(m));
  }
  *next_col = static_cast<std::size_t>(c);
  return at;
}

// Sixteen segments' clip and walk set-up, lane for lane the float operations of
// traceSegment. Marks the start cells; returns the lanes that walk (the others end there or
// miss the grid), their state in the registers given.
struct Lanes {
  __m512i p, step_u, step_v, left_u, left_v;
  __m512 next_u, next_v, delta_u, delta_v;
};

// One Liang-Barsky clip of traceSegment (p t <= q) for 16 lanes: rejected lanes leave `ok`
// (their t0, t1 are never used again).
HFSD_AVX512_TARGET inline void clip16(__m512 p, __m512 q, __m512& t0, __m512& t1, __mmask16& ok) {
  const __m512 zero = _mm512_setzero_ps();
  const __mmask16 pz = _mm512_cmp_ps_mask(p, zero, _CMP_EQ_OQ);
  ok &= static_cast<__mmask16>(~pz | _mm512_cmp_ps_mask(q, zero, _CMP_GE_OQ));
  const __m512 t = _mm512_div_ps(q, p);
  const __mmask16 neg = static_cast<__mmask16>(~pz & _mm512_cmp_ps_mask(p, zero, _CMP_LT_OQ));
  const __mmask16 pos = static_cast<__mmask16>(~pz & ~neg);
  ok &= static_cast<__mmask16>(~(neg & _mm512_cmp_ps_mask(t, t1, _CMP_GT_OQ)));
  ok &= static_cast<__mmask16>(~(pos & _mm512_cmp_ps_mask(t, t0, _CMP_LT_OQ)));
  t0 = _mm512_mask_mov_ps(t0, neg & _mm512_cmp_ps_mask(t0, t, _CMP_LT_OQ), t);  // std::max(t0, t)
  t1 = _mm512_mask_mov_ps(t1, pos & _mm512_cmp_ps_mask(t, t1, _CMP_LT_OQ), t);  // std::min(t1, t)
}

// std::clamp(static_cast<int>(x), 0, hi) for 16 lanes. The zero-masking forms with every lane
// set are the same instructions; GCC 12's plain forms warn of an uninitialised operand of
// their own (as maxPs / minPs in simd.hpp).
HFSD_AVX512_TARGET inline __m512i cell16(__m512 x, __m512i hi) {
  const __m512i c = _mm512_maskz_cvttps_epi32(0xFFFF, x);
  return _mm512_maskz_min_epi32(0xFFFF, _mm512_maskz_max_epi32(0xFFFF, c, _mm512_setzero_si512()), hi);
}

HFSD_AVX512_TARGET __mmask16 setup16(__mmask16 in, const float* pu0, const float* pv0, const float* pu1,
                                     const float* pv1, int width, int height, std::uint8_t* mark, Lanes& s) {
  const __m512 u0 = _mm512_maskz_loadu_ps(in, pu0), v0 = _mm512_maskz_loadu_ps(in, pv0);
  const __m512 u1 = _mm512_maskz_loadu_ps(in, pu1), v1 = _mm512_maskz_loadu_ps(in, pv1);
  const __m512 zero = _mm512_setzero_ps(), one = _mm512_set1_ps(1.0F);
  const __m512 W = _mm512_set1_ps(static_cast<float>(width)), H = _mm512_set1_ps(static_cast<float>(height));
  const __m512 du = _mm512_sub_ps(u1, u0), dv = _mm512_sub_ps(v1, v0);
  const __mmask16 inside = _mm512_cmp_ps_mask(u0, zero, _CMP_GE_OQ) & _mm512_cmp_ps_mask(v0, zero, _CMP_GE_OQ) &
                           _mm512_cmp_ps_mask(u0, W, _CMP_LT_OQ) & _mm512_cmp_ps_mask(v0, H, _CMP_LT_OQ) &
                           _mm512_cmp_ps_mask(u1, zero, _CMP_GE_OQ) & _mm512_cmp_ps_mask(v1, zero, _CMP_GE_OQ) &
                           _mm512_cmp_ps_mask(u1, W, _CMP_LT_OQ) & _mm512_cmp_ps_mask(v1, H, _CMP_LT_OQ);
  __m512 t0 = zero, t1 = one;
  __mmask16 ok = in;
  // The clip only for lanes that need it: the inside ones take t0 = 0, t1 = 1 and are kept
  // whatever it says (most blocks: every segment inside the grid, no clip at all).
  if (static_cast<__mmask16>(in & ~inside) != 0) {
    ok = 0xFFFF;
    const __m512 eps = _mm512_set1_ps(kClipEps);
    const __m512 sign = _mm512_set1_ps(-0.0F);
    clip16(_mm512_xor_ps(du, sign), u0, t0, t1, ok);
    clip16(du, _mm512_sub_ps(_mm512_sub_ps(W, eps), u0), t0, t1, ok);
    clip16(_mm512_xor_ps(dv, sign), v0, t0, t1, ok);
    clip16(dv, _mm512_sub_ps(_mm512_sub_ps(H, eps), v0), t0, t1, ok);
    ok &= static_cast<__mmask16>(~_mm512_cmp_ps_mask(t0, t1, _CMP_GT_OQ));
    ok = static_cast<__mmask16>((ok | inside) & in);
    t0 = _mm512_mask_mov_ps(t0, inside, zero);
    t1 = _mm512_mask_mov_ps(t1, inside, one);
  }
  const __m512 su = _mm512_add_ps(u0, _mm512_mul_ps(t0, du)), sv = _mm512_add_ps(v0, _mm512_mul_ps(t0, dv));
  const __m512 eu = _mm512_add_ps(u0, _mm512_mul_ps(t1, du)), ev = _mm512_add_ps(v0, _mm512_mul_ps(t1, dv));
  const __m512i izero = _mm512_setzero_si512();
  const __m512i wmax = _mm512_set1_epi32(width - 1), hmax = _mm512_set1_epi32(height - 1);
  const __m512i iu = cell16(su, wmax), iv = cell16(sv, hmax), ju = cell16(eu, wmax), jv = cell16(ev, hmax);
  const __m512i ione = _mm512_set1_epi32(1), iw = _mm512_set1_epi32(width);
  const __mmask16 up_u = _mm512_cmpgt_epi32_mask(ju, iu), up_v = _mm512_cmpgt_epi32_mask(jv, iv);
  s.p = _mm512_add_epi32(_mm512_mullo_epi32(iv, iw), iu);
  s.step_u = _mm512_mask_mov_epi32(_mm512_sub_epi32(izero, ione), up_u, ione);
  s.step_v = _mm512_mask_mov_epi32(_mm512_sub_epi32(izero, iw), up_v, iw);
  const __m512 inf = _mm512_set1_ps(std::numeric_limits<float>::infinity());
  const __m512 adu = _mm512_abs_ps(du), adv = _mm512_abs_ps(dv);
  const __mmask16 mu = _mm512_cmp_ps_mask(adu, zero, _CMP_GT_OQ), mv = _mm512_cmp_ps_mask(adv, zero, _CMP_GT_OQ);
  s.delta_u = _mm512_mask_div_ps(inf, mu, one, adu);
  s.delta_v = _mm512_mask_div_ps(inf, mv, one, adv);
  const __m512 fiu = _mm512_maskz_cvtepi32_ps(0xFFFF, iu), fiv = _mm512_maskz_cvtepi32_ps(0xFFFF, iv);
  const __m512 ru = _mm512_mask_mov_ps(_mm512_sub_ps(su, fiu), up_u, _mm512_sub_ps(_mm512_add_ps(fiu, one), su));
  const __m512 rv = _mm512_mask_mov_ps(_mm512_sub_ps(sv, fiv), up_v, _mm512_sub_ps(_mm512_add_ps(fiv, one), sv));
  s.next_u = _mm512_mask_div_ps(inf, mu, ru, adu);
  s.next_v = _mm512_mask_div_ps(inf, mv, rv, adv);
  s.left_u = _mm512_maskz_abs_epi32(0xFFFF, _mm512_sub_epi32(ju, iu));  // zero-masking forms: as cell16
  s.left_v = _mm512_maskz_abs_epi32(0xFFFF, _mm512_sub_epi32(jv, iv));
  // the start cells
  alignas(64) std::int32_t idx[16];
  _mm512_store_si512(idx, _mm512_mask_mov_epi32(_mm512_set1_epi32(width * height), ok, s.p));
  for (int k = 0; k < 16; ++k) mark[idx[k]] = 1;
  const __mmask16 walks = _mm512_cmpgt_epi32_mask(_mm512_add_epi32(s.left_u, s.left_v), izero);
  return ok & walks;
}

}  // namespace

#endif  // HFSD_AVX512

template <bool kMetric>
void RayCaster::queueRow(int n, const std::int32_t* take, const float* u0, const float* v0, const float* u1,
                         const float* v1, float ox, float oy, float inv) {
#ifdef HFSD_AVX512
  if (vector_) {
    ToCells tc;
    tc.ox = ox;
    tc.oy = oy;
    tc.inv = inv;
    std::size_t col = 0;
    for (;;) {
      queued_ = compressRow<kMetric>(n, take, u0, v0, u1, v1, tc, qu0_.data(), qv0_.data(), qu1_.data(), qv1_.data(),
                                     queued_, kQueueCap, &col);
      if (static_cast<int>(col) >= n) break;
      flush(false);  // the queue is full: set up and walk what it holds
    }
    if (queued_ >= kBlock) flush(false);
    return;
  }
#endif
  const auto cu = [&](float x) { return kMetric ? (x - ox) * inv : x; };
  const auto cv = [&](float y) { return kMetric ? (y - oy) * inv : y; };
  for (int c = 0; c < n; ++c) {
    if (!take[c]) continue;
    if (queued_ == kBlock) flush(false);
    qu0_[queued_] = cu(u0[c]);
    qv0_[queued_] = cv(v0[c]);
    qu1_[queued_] = cu(u1[c]);
    qv1_[queued_] = cv(v1[c]);
    ++queued_;
  }
}

void RayCaster::addRow(int n, const std::int32_t* take, const float* u0, const float* v0, const float* u1,
                       const float* v1) {
  queueRow<false>(n, take, u0, v0, u1, v1, 0.0F, 0.0F, 1.0F);
}

void RayCaster::addRowMetric(int n, const std::int32_t* take, const float* x0, const float* y0, const float* x1,
                             const float* y1, float ox, float oy, float inv) {
  queueRow<true>(n, take, x0, y0, x1, y1, ox, oy, inv);
}

void RayCaster::finish() { flush(true); }

void RayCaster::flush(bool drain) {
  const auto t0 = std::chrono::steady_clock::now();
  if (vector_) {
    setupBlock();
    walk(drain);
  } else {
    for (std::size_t i = 0; i < queued_; ++i) traceSegment(qu0_[i], qv0_[i], qu1_[i], qv1_[i], width_, height_, mark_);
    queued_ = 0;
  }
  ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

#ifdef HFSD_AVX512
HFSD_AVX512_TARGET
#endif
void RayCaster::setupBlock() {
#ifdef HFSD_AVX512
  Lanes s;
  std::size_t at = ready_;
  for (std::size_t i = 0; i < queued_; i += 16) {
    const __mmask16 in = firstLanes(static_cast<int>(queued_ - i));
    const __mmask16 m =
        setup16(in, qu0_.data() + i, qv0_.data() + i, qu1_.data() + i, qv1_.data() + i, width_, height_, mark_, s);
    if (m == 0) continue;
    _mm512_storeu_si512(sp_.data() + at, _mm512_maskz_compress_epi32(m, s.p));
    _mm512_storeu_si512(sstep_u_.data() + at, _mm512_maskz_compress_epi32(m, s.step_u));
    _mm512_storeu_si512(sstep_v_.data() + at, _mm512_maskz_compress_epi32(m, s.step_v));
    _mm512_storeu_si512(sleft_u_.data() + at, _mm512_maskz_compress_epi32(m, s.left_u));
    _mm512_storeu_si512(sleft_v_.data() + at, _mm512_maskz_compress_epi32(m, s.left_v));
    _mm512_storeu_ps(snext_u_.data() + at, _mm512_maskz_compress_ps(m, s.next_u));
    _mm512_storeu_ps(snext_v_.data() + at, _mm512_maskz_compress_ps(m, s.next_v));
    _mm512_storeu_ps(sdelta_u_.data() + at, _mm512_maskz_compress_ps(m, s.delta_u));
    _mm512_storeu_ps(sdelta_v_.data() + at, _mm512_maskz_compress_ps(m, s.delta_v));
    at += static_cast<std::size_t>(__builtin_popcount(m));
  }
  ready_ = at;
  queued_ = 0;
#endif
}

#ifdef HFSD_AVX512
HFSD_AVX512_TARGET
#endif
void RayCaster::walk(bool drain) {
#ifdef HFSD_AVX512
  __m512i p = _mm512_load_si512(lp_), step_u = _mm512_load_si512(lstep_u_), step_v = _mm512_load_si512(lstep_v_);
  __m512i left_u = _mm512_load_si512(lleft_u_), left_v = _mm512_load_si512(lleft_v_);
  __m512 next_u = _mm512_load_ps(lnext_u_), next_v = _mm512_load_ps(lnext_v_);
  __m512 delta_u = _mm512_load_ps(ldelta_u_), delta_v = _mm512_load_ps(ldelta_v_);
  const __m512i izero = _mm512_setzero_si512(), ione = _mm512_set1_epi32(1);
  const __m512i spare = _mm512_set1_epi32(width_ * height_);
  std::uint8_t* const mark = mark_;
  std::size_t q = 0;
  const std::size_t ready = ready_;
  alignas(64) std::int32_t idx[16];
  for (;;) {
    __mmask16 idle = _mm512_cmpeq_epi32_mask(_mm512_add_epi32(left_u, left_v), izero);
    if (idle) {
      const std::size_t avail = ready - q;
      if (avail > 0 && (__builtin_popcount(idle) >= kRefill || idle == 0xFFFF)) {
        __mmask16 take = idle;
        std::size_t k = static_cast<std::size_t>(__builtin_popcount(take));
        while (k > avail) {  // keep the lowest `avail` idle lanes
          take = static_cast<__mmask16>(take & ~(1U << (31 - __builtin_clz(static_cast<unsigned>(take)))));
          --k;
        }
        p = _mm512_mask_expand_epi32(p, take, _mm512_loadu_si512(sp_.data() + q));
        step_u = _mm512_mask_expand_epi32(step_u, take, _mm512_loadu_si512(sstep_u_.data() + q));
        step_v = _mm512_mask_expand_epi32(step_v, take, _mm512_loadu_si512(sstep_v_.data() + q));
        left_u = _mm512_mask_expand_epi32(left_u, take, _mm512_loadu_si512(sleft_u_.data() + q));
        left_v = _mm512_mask_expand_epi32(left_v, take, _mm512_loadu_si512(sleft_v_.data() + q));
        next_u = _mm512_mask_expand_ps(next_u, take, _mm512_loadu_ps(snext_u_.data() + q));
        next_v = _mm512_mask_expand_ps(next_v, take, _mm512_loadu_ps(snext_v_.data() + q));
        delta_u = _mm512_mask_expand_ps(delta_u, take, _mm512_loadu_ps(sdelta_u_.data() + q));
        delta_v = _mm512_mask_expand_ps(delta_v, take, _mm512_loadu_ps(sdelta_v_.data() + q));
        q += k;
        idle = static_cast<__mmask16>(idle & ~take);
      } else if (avail == 0 && (!drain || idle == 0xFFFF)) {
        break;  // more segments to come first, or all done
      }
    }
    // One step of every walking lane: along u where its next u border comes first.
    const __mmask16 act = static_cast<__mmask16>(~idle);
    const __mmask16 tu =
        act & (_mm512_cmpeq_epi32_mask(left_v, izero) |
               (_mm512_cmpgt_epi32_mask(left_u, izero) & _mm512_cmp_ps_mask(next_u, next_v, _CMP_LT_OQ)));
    const __mmask16 tv = static_cast<__mmask16>(act & ~tu);
    p = _mm512_mask_add_epi32(p, tu, p, step_u);
    p = _mm512_mask_add_epi32(p, tv, p, step_v);
    next_u = _mm512_mask_add_ps(next_u, tu, next_u, delta_u);
    next_v = _mm512_mask_add_ps(next_v, tv, next_v, delta_v);
    left_u = _mm512_mask_sub_epi32(left_u, tu, left_u, ione);
    left_v = _mm512_mask_sub_epi32(left_v, tv, left_v, ione);
    _mm512_store_si512(idx, _mm512_mask_mov_epi32(spare, act, p));
    for (int k = 0; k < 16; ++k) mark[idx[k]] = 1;
  }
  ready_ = 0;
  _mm512_store_si512(lp_, p);
  _mm512_store_si512(lstep_u_, step_u);
  _mm512_store_si512(lstep_v_, step_v);
  _mm512_store_si512(lleft_u_, left_u);
  _mm512_store_si512(lleft_v_, left_v);
  _mm512_store_ps(lnext_u_, next_u);
  _mm512_store_ps(lnext_v_, next_v);
  _mm512_store_ps(ldelta_u_, delta_u);
  _mm512_store_ps(ldelta_v_, delta_v);
#else
  (void)drain;
#endif
}

}  // namespace detail
}  // namespace hfsd
