// SPDX-License-Identifier: GPL-3.0-or-later
// The random distributions of the tests, the same numbers on every platform. std::mt19937 is specified to the
// bit, but std::normal_distribution, std::uniform_real_distribution and std::uniform_int_distribution are not:
// libc++ (the Windows and macOS builds, docs/platforms.md) draws other numbers from the same engine than
// libstdc++ (Linux), so a test's synthetic data, and every threshold tuned on it, would differ per platform.
// These classes write out the algorithms libstdc++ uses (GCC 12 to 14, Debian 12 and 13), so that the data the
// tests were written against is what every platform's tests see:
//   canonical<T>(g)           generate_canonical<T, digits(T)>: sum_k (g() - min) R^k / R^m with R = 2^w the
//                             engine's range, m words to cover T's mantissa (32-bit engine: 1 for float, 2 for
//                             double; 64-bit: 1), below 1
//   uniform_real_distribution a + (b - a) canonical
//   normal_distribution       Marsaglia's polar method, the second value of each pair kept for the next call
//   uniform_int_distribution  Lemire's multiply-shift with rejection (products twice the engine's width)
// Engines of 32 bits (std::mt19937) and 64 bits (std::mt19937_64) are supported. The tests are compiled with
// -ffp-contract=off (native/tests/CMakeLists.txt), so no compiler fuses these multiply-adds; std::log and
// std::sqrt come from each platform's C library, correctly rounded or within an ulp of it.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include <Eigen/Core>

namespace coverbal::testing {

template <class Urbg>
constexpr int engine_bits() {
  static_assert(Urbg::max() - Urbg::min() == 0xffffffffu || Urbg::max() - Urbg::min() == ~std::uint64_t{0},
                "portable_random.h supports 32-bit and 64-bit engines");
  return Urbg::max() - Urbg::min() == 0xffffffffu ? 32 : 64;
}

template <class T, class Urbg>
T canonical(Urbg& g) {
  static_assert(std::is_floating_point<T>::value, "canonical<T>: T must be a floating-point type");
  constexpr int bits = engine_bits<Urbg>();
  constexpr int words = (std::numeric_limits<T>::digits + bits - 1) / bits;
  const T range = bits == 32 ? static_cast<T>(4294967296.0) : static_cast<T>(18446744073709551616.0);
  T sum = 0;
  T scale = 1;
  for (int k = 0; k < words; ++k) {
    sum += static_cast<T>(g() - Urbg::min()) * scale;
    scale *= range;
  }
  const T r = sum / scale;
  return r >= T(1) ? std::nextafter(T(1), T(0)) : r;
}

template <class T = double>
class uniform_real_distribution {
 public:
  explicit uniform_real_distribution(T a = 0, T b = 1) : a_(a), b_(b) {}
  template <class Urbg>
  T operator()(Urbg& g) {
    return canonical<T>(g) * (b_ - a_) + a_;
  }

 private:
  T a_, b_;
};

template <class T = double>
class normal_distribution {
 public:
  explicit normal_distribution(T mean = 0, T stddev = 1) : mean_(mean), stddev_(stddev) {}
  void reset() { saved_available_ = false; }
  template <class Urbg>
  T operator()(Urbg& g) {
    T ret;
    if (saved_available_) {
      saved_available_ = false;
      ret = saved_;
    } else {
      T x, y, r2;
      do {
        x = T(2.0) * canonical<T>(g) - T(1.0);
        y = T(2.0) * canonical<T>(g) - T(1.0);
        r2 = x * x + y * y;
      } while (r2 > T(1.0) || r2 == T(0.0));
      const T mult = std::sqrt(-2 * std::log(r2) / r2);
      saved_ = x * mult;
      saved_available_ = true;
      ret = y * mult;
    }
    return ret * stddev_ + mean_;
  }

 private:
  T mean_, stddev_;
  T saved_ = 0;
  bool saved_available_ = false;
};

template <class T = int>
class uniform_int_distribution {
 public:
  explicit uniform_int_distribution(T a = 0, T b = std::numeric_limits<T>::max()) : a_(a), b_(b) {}
  template <class Urbg>
  T operator()(Urbg& g) {
    static_assert(sizeof(T) == 4, "uniform_int_distribution: 32-bit integers (narrower ones promote differently)");
    using U = typename std::make_unsigned<T>::type;
    const std::uint32_t range = static_cast<U>(static_cast<U>(b_) - static_cast<U>(a_));
    if (engine_bits<Urbg>() == 32) {
      if (range == 0xffffffffu) return static_cast<T>(static_cast<U>(g() - Urbg::min()) + static_cast<U>(a_));
      return static_cast<T>(static_cast<U>(lemire<std::uint32_t, std::uint64_t>(g, range + 1u)) + static_cast<U>(a_));
    }
    __extension__ typedef unsigned __int128 u128;  // GCC and clang on every 64-bit target of the project
    return static_cast<T>(static_cast<U>(lemire<std::uint64_t, u128>(g, std::uint64_t{range} + 1u)) +
                          static_cast<U>(a_));
  }

 private:
  // A number in [0, n) from the engine: the high word of g() * n, rejecting the low words below 2^w mod n.
  template <class W, class Wide, class Urbg>
  static W lemire(Urbg& g, W n) {
    Wide product = static_cast<Wide>(g() - Urbg::min()) * n;
    W low = static_cast<W>(product);
    if (low < n) {
      const W threshold = static_cast<W>(-n) % n;
      while (low < threshold) {
        product = static_cast<Wide>(g() - Urbg::min()) * n;
        low = static_cast<W>(product);
      }
    }
    return static_cast<W>(product >> (8 * sizeof(W)));
  }

  T a_, b_;
};

// An r x c matrix of independent N(0, scale^2) draws (column-major order), the same on every platform.
template <class Urbg>
Eigen::MatrixXd random_matrix(Eigen::Index r, Eigen::Index c, Urbg& rng, double scale = 1.0) {
  normal_distribution<double> n(0.0, scale);
  Eigen::MatrixXd m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = n(rng);
  return m;
}

}  // namespace coverbal::testing
