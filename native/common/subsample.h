// SPDX-License-Identifier: GPL-3.0-or-later
// Deterministic subsampling: m of n items spread evenly, each the centre of its share of the range.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace coverbal {

// Indices floor((i + 1/2) n / m) for i < m: increasing, in [0, n), distinct when m <= n.
inline std::vector<Eigen::Index> evenly_spaced_indices(Eigen::Index n, Eigen::Index m) {
  std::vector<Eigen::Index> out;
  out.reserve(static_cast<size_t>(m));
  for (Eigen::Index i = 0; i < m; ++i)
    out.push_back(static_cast<Eigen::Index>((static_cast<double>(i) + 0.5) * static_cast<double>(n) /
                                            static_cast<double>(m)));
  return out;
}

}  // namespace coverbal
