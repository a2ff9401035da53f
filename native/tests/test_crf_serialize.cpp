// SPDX-License-Identifier: GPL-3.0-or-later
// CRF model persistence: exact round trips, and clear errors for truncated, foreign or future files.
#include <filesystem>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "crf/serialize.h"
#include "crf/train.h"
#include "portable_random.h"

using namespace coverbal::crf;
using coverbal::InputError;

namespace {

CrfModel small_trained_model(std::vector<Eigen::MatrixXd>& x) {
  std::mt19937 rng(17);
  coverbal::testing::normal_distribution<double> n(0.0, 1.0);
  std::vector<std::vector<int>> y;
  for (int s = 0; s < 3; ++s) {
    Eigen::MatrixXd f(50, 3);
    std::vector<int> labels(50);
    for (int t = 0; t < 50; ++t) {
      f.row(t) << n(rng), n(rng), n(rng);
      labels[static_cast<size_t>(t)] = (f(t, 0) + 0.5 * f(t, 1) > 0) ? (t % 3 == 0 ? 2 : 1) : 0;
    }
    x.push_back(f);
    y.push_back(labels);
  }
  TrainConfig config;
  config.observation.context = 1;
  config.observation.lag = 1;
  config.observation.bins = 4;
  config.lbfgs.max_iterations = 30;
  // names that need escaping in the JSON config
  return train_crf(x, y, {"non-gesture", "say \"hi\"\\", "g\u00e9ste\n"}, config).model;
}

}  // namespace

TEST(CrfSerialize, BytesRoundTripExactly) {
  std::vector<Eigen::MatrixXd> x;
  const CrfModel model = small_trained_model(x);
  const std::string bytes = save_crf_bytes(model);
  const CrfModel loaded = load_crf_bytes(bytes);
  EXPECT_EQ(loaded.label_names, model.label_names);
  EXPECT_EQ(loaded.state_weights, model.state_weights);
  EXPECT_EQ(loaded.chain.transition, model.chain.transition);
  EXPECT_EQ(loaded.observations.bin_edges(), model.observations.bin_edges());
  EXPECT_EQ(loaded.observations.config().lag, 1);
  EXPECT_EQ(save_crf_bytes(loaded), bytes);
  const Prediction a = model.predict(x[0]), b = loaded.predict(x[0]);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.marginals, b.marginals);
}

TEST(CrfSerialize, ArraysRoundTripAndFiles) {
  std::vector<Eigen::MatrixXd> x;
  const CrfModel model = small_trained_model(x);
  const CrfArrays arrays = to_arrays(model);
  EXPECT_EQ(arrays.arrays.count("state_weights"), 1u);
  EXPECT_NE(arrays.config_json.find("\"version\":1"), std::string::npos);
  EXPECT_EQ(from_arrays(arrays).state_weights, model.state_weights);
  CrfArrays broken = arrays;
  broken.arrays["transition"] = Eigen::MatrixXd::Zero(2, 2);
  EXPECT_THROW(from_arrays(broken), InputError);
  broken = arrays;
  broken.arrays.erase("bin_edges");
  EXPECT_THROW(from_arrays(broken), InputError);

  const auto path = std::filesystem::temp_directory_path() / ("coverbal_crf_test_" + std::to_string(std::random_device{}()) + ".crf");
  save_crf_file(model, path.string());
  EXPECT_EQ(load_crf_file(path.string()).state_weights, model.state_weights);
  std::filesystem::remove(path);
  EXPECT_THROW(load_crf_file(path.string()), InputError);
}

TEST(CrfSerialize, RejectsDamagedInput) {
  std::vector<Eigen::MatrixXd> x;
  const std::string bytes = save_crf_bytes(small_trained_model(x));
  // every strict prefix is a clear InputError, never a crash or a silently wrong model
  for (size_t n = 0; n < bytes.size(); n += (n < 200 ? 1 : 97))
    EXPECT_THROW(load_crf_bytes(std::string_view(bytes).substr(0, n)), InputError) << "prefix " << n;
  EXPECT_THROW(load_crf_bytes(bytes + "x"), InputError);
  std::string foreign = bytes;
  foreign[0] = 'X';
  EXPECT_THROW(load_crf_bytes(foreign), InputError);
  std::string future = bytes;
  future[8] = static_cast<char>(kCrfFormatVersion + 1);
  try {
    load_crf_bytes(future, "future.crf");
    FAIL() << "future version accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("version"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("future.crf"), std::string::npos) << e.what();
  }
}
