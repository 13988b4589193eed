// Splits [0, n) into `bands` contiguous pieces and runs them on OpenCV's thread pool
// (cv::parallel_for_); one band (or n < 2) runs inline with no threading machinery, so
// the single-thread path allocates nothing. Every piece is computed exactly as the whole
// would be, so the results do not depend on the number of bands.
#pragma once

#include <algorithm>

#include <opencv2/core/utility.hpp>

namespace hfsd {

/// As forBands, with the band's index: f(b, begin, end), b in [0, min(bands, n)).
template <class F>
void forBandsIndexed(int n, int bands, const F& f) {
  bands = std::min(bands, n);
  if (bands <= 1) {
    if (n > 0) f(0, 0, n);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, bands),
      [&](const cv::Range& r) {
        for (int b = r.start; b < r.end; ++b) {
          f(b, static_cast<int>(static_cast<long>(n) * b / bands),
            static_cast<int>(static_cast<long>(n) * (b + 1) / bands));
        }
      },
      bands);
}

template <class F>
void forBands(int n, int bands, const F& f) {
  forBandsIndexed(n, bands, [&f](int, int begin, int end) { f(begin, end); });
}

}  // namespace hfsd
