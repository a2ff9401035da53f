// SPDX-License-Identifier: GPL-3.0-or-later
// portable_random.h draws what libstdc++'s distributions draw, so that the tests' synthetic data is the same on
// every platform: checked draw for draw against the standard library where it is libstdc++ (Linux), and against
// fixed values everywhere (the Windows and macOS builds run this file on libc++).
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "portable_random.h"

namespace {

using namespace coverbal::testing;

#if defined(__GLIBCXX__)
template <class Engine>
void expect_same_as_libstdcxx(unsigned seed) {
  Engine a(seed), b(seed);
  std::normal_distribution<double> sn(0.5, 2.0);
  normal_distribution<double> pn(0.5, 2.0);
  std::normal_distribution<float> snf(0.0f, 1.0f);
  normal_distribution<float> pnf(0.0f, 1.0f);
  std::uniform_real_distribution<double> su(-3.0, 7.0);
  uniform_real_distribution<double> pu(-3.0, 7.0);
  for (int range : {1, 2, 3, 7, 100, 1000003}) {
    std::uniform_int_distribution<int> si(-5, range);
    uniform_int_distribution<int> pi(-5, range);
    for (int i = 0; i < 2000; ++i) ASSERT_EQ(si(a), pi(b)) << "uniform_int [-5, " << range << "] draw " << i;
  }
  std::uniform_int_distribution<int> sfull(std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
  uniform_int_distribution<int> pfull(std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
  for (int i = 0; i < 2000; ++i) {
    ASSERT_EQ(sn(a), pn(b)) << "normal draw " << i;
    ASSERT_EQ(snf(a), pnf(b)) << "normal<float> draw " << i;
    ASSERT_EQ(su(a), pu(b)) << "uniform_real draw " << i;
    ASSERT_EQ(sfull(a), pfull(b)) << "uniform_int full range draw " << i;
  }
}

TEST(PortableRandom, DrawsWhatLibstdcxxDraws) {
  expect_same_as_libstdcxx<std::mt19937>(42);
  expect_same_as_libstdcxx<std::mt19937_64>(7);
}
#endif

// The first draws from seed 1, as libstdc++ 12 makes them: the same on every platform's standard library.
TEST(PortableRandom, FixedDrawsOnEveryPlatform) {
  std::mt19937 g(1);
  normal_distribution<double> n;
  uniform_int_distribution<int> k(0, 9);
  uniform_real_distribution<double> u;
  std::vector<double> got = {n(g), n(g), static_cast<double>(k(g)), u(g)};
  std::mt19937_64 g64(1);
  normal_distribution<double> n64;
  got.push_back(n64(g64));
  got.push_back(static_cast<double>(uniform_int_distribution<int>(0, 99)(g64)));
  const std::vector<double> want = {-0.54974617895544964, -1.4028727091279209, 1, 0.34556072517016689, -0.38683176162103994, 35};
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_DOUBLE_EQ(got[i], want[i]) << "draw " << i;
}

}  // namespace
