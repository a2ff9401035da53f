// SPDX-License-Identifier: GPL-3.0-or-later
// GpdmModel <-> named arrays (the model file's gpdm.* tensors, docs/model-format.md).
#include <cmath>
#include <stdexcept>

#include "learn/gp/gpdm.h"

namespace coverbal::gp {

namespace {
Eigen::MatrixXd scalar(double v) { return Eigen::MatrixXd::Constant(1, 1, v); }
Eigen::MatrixXd kernel_array(const Kernel& k) {
  Eigen::MatrixXd a(1, 7);
  a << k.rbf_variance, k.rbf_inverse_width, k.linear_variance, k.bias, k.noise_precision, k.has_linear ? 1 : 0,
      k.has_bias ? 1 : 0;
  return a;
}
Kernel kernel_from(const Eigen::MatrixXd& a) {
  if (a.size() != 7) throw std::invalid_argument("gpdm from_arrays: kernel arrays must have 7 entries");
  Kernel k;
  k.rbf_variance = a(0);
  k.rbf_inverse_width = a(1);
  k.linear_variance = a(2);
  k.bias = a(3);
  k.noise_precision = a(4);
  k.has_linear = a(5) != 0;
  k.has_bias = a(6) != 0;
  return k;
}
template <class V>
Eigen::MatrixXd int_row(const V& v) {
  Eigen::MatrixXd a(1, static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) a(0, static_cast<Eigen::Index>(i)) = v[i];
  return a;
}
std::vector<int> ints(const Eigen::MatrixXd& a) {
  std::vector<int> v;
  for (Eigen::Index i = 0; i < a.size(); ++i) v.push_back(static_cast<int>(std::lround(a.data()[i])));
  return v;
}
}  // namespace

std::map<std::string, Eigen::MatrixXd> GpdmModel::arrays() const {
  std::map<std::string, Eigen::MatrixXd> a;
  a["gpdm.mean"] = mean.transpose();
  a["gpdm.scales"] = scales.transpose();
  a["gpdm.active_dims"] = int_row(active_dims);
  a["gpdm.X"] = X;
  a["gpdm.sequence_lengths"] = int_row(sequence_lengths);
  a["gpdm.mapping_kernel"] = kernel_array(mapping);
  a["gpdm.dynamics_kernel"] = kernel_array(dynamics);
  a["gpdm.inducing"] = inducing;
  a["gpdm.inducing_dynamics"] = inducing_dynamics;
  a["gpdm.support"] = support;
  a["gpdm.alpha"] = alpha;
  a["gpdm.variance_matrix"] = variance_matrix;
  a["gpdm.fitted"] = fitted;
  a["gpdm.format_version"] = scalar(1);
  return a;
}

GpdmModel GpdmModel::from_arrays(const std::map<std::string, Eigen::MatrixXd>& a) {
  auto get = [&](const char* name) -> const Eigen::MatrixXd& {
    auto it = a.find(name);
    if (it == a.end()) throw std::invalid_argument(std::string("gpdm from_arrays: missing array ") + name);
    return it->second;
  };
  if (get("gpdm.format_version")(0) != 1) throw std::invalid_argument("gpdm from_arrays: unknown format version");
  GpdmModel m;
  m.mean = get("gpdm.mean").transpose();
  m.scales = get("gpdm.scales").transpose();
  m.active_dims = ints(get("gpdm.active_dims"));
  m.X = get("gpdm.X");
  m.sequence_lengths = ints(get("gpdm.sequence_lengths"));
  m.mapping = kernel_from(get("gpdm.mapping_kernel"));
  m.dynamics = kernel_from(get("gpdm.dynamics_kernel"));
  m.inducing = get("gpdm.inducing");
  m.inducing_dynamics = get("gpdm.inducing_dynamics");
  m.support = get("gpdm.support");
  m.alpha = get("gpdm.alpha");
  m.variance_matrix = get("gpdm.variance_matrix");
  m.fitted = get("gpdm.fitted");
  const Eigen::Index d = m.mean.size();
  if (m.scales.size() != d || m.support.cols() != m.X.cols() || m.alpha.rows() != m.support.rows() ||
      m.alpha.cols() != static_cast<Eigen::Index>(m.active_dims.size()) ||
      m.variance_matrix.rows() != m.support.rows() || m.variance_matrix.cols() != m.support.rows())
    throw std::invalid_argument("gpdm from_arrays: inconsistent array shapes");
  for (int j : m.active_dims)
    if (j < 0 || j >= d) throw std::invalid_argument("gpdm from_arrays: active_dims out of range");
  return m;
}

}  // namespace coverbal::gp
