// SPDX-License-Identifier: GPL-3.0-or-later
// End to end: train a tiny model on generated takes and on a 20 s excerpt of a real take, generate, check
// the motion; damaged and wrong-version model files and unreadable audio give clean errors.
#include <sndfile.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/error.h"
#include "model/coverbal_model.h"
#include "model/generation.h"
#include "model/training.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "synthetic_takes.h"
#include "test_support.h"

using namespace coverbal;
using namespace coverbal::testing;
namespace fs = std::filesystem;

namespace {


model::TrainOptions tiny_options() {
  model::TrainOptions o;
  o.gpdm.latent_dim = 3;
  o.gpdm.lbfgs.max_iterations = 40;
  o.gpdm.blas_threads = 1;
  o.predictors.max_iterations = 30;
  o.crf.lbfgs.max_iterations = 60;
  o.crf.observation.context = 2;
  return o;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = std::min(a.size(), b.size());
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) ma += a[i], mb += b[i];
  ma /= n;
  mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
  return sab / std::sqrt(saa * sbb + 1e-300);
}

class SyntheticModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    std::vector<model::TakeSpec> takes;
    for (int i = 0; i < 2; ++i) {
      const std::string bvh = dir_->file("take" + std::to_string(i) + ".bvh");
      const std::string wav = dir_->file("take" + std::to_string(i) + ".wav");
      motion::write_bvh(bvh, synthetic_take(10.0, 60.0, 1.3 * i));
      write_wav(wav, synthetic_speech(10.0, 16000, 11u + static_cast<unsigned>(i)), 16000);
      takes.push_back({bvh, wav});
    }
    model_ = new model::CoverbalModel(model::train_model(takes, tiny_options()));
    write_wav(dir_->file("unseen.wav"), synthetic_speech(10.0, 22050, 99), 22050);
  }
  static void TearDownTestSuite() {
    delete model_;
    delete dir_;
  }
  static TempDir* dir_;
  static model::CoverbalModel* model_;
};
TempDir* SyntheticModel::dir_ = nullptr;
model::CoverbalModel* SyntheticModel::model_ = nullptr;

}  // namespace

TEST_F(SyntheticModel, GeneratedBvhHasRequestedRateLengthAndFollowsTheLabels) {
  audio::FeatureConfig fc;
  fc.fps = model_->fps;
  const audio::FeatureTrack ft = audio::compute_features_file(dir_->file("unseen.wav"), fc);
  for (double fps : {30.0, 29.97, 24.0}) {
    model::GenerateOptions opt;
    opt.fps = fps;
    const model::Generated g = model::generate_from_features(*model_, ft, opt);
    const std::string out = dir_->file("out.bvh");
    motion::write_bvh(out, g.motion);
    const motion::Motion back = motion::read_bvh(out);
    EXPECT_NEAR(back.fps(), fps, 1e-4);
    EXPECT_NEAR(back.frames(), 10.0 * fps, 1.0) << fps;
    // Not a constant pose.
    EXPECT_GT((back.channels.rowwise() - back.channels.colwise().mean()).cwiseAbs().maxCoeff(), 5.0);
    // The CRF finds the speech (speaking <=> gesture in this data).
    int agree = 0;
    for (size_t t = 0; t < g.labels.size(); ++t) agree += (g.labels[t] == 1) == speaking_at((t + 0.5) / model_->fps - 0.15);
    EXPECT_GT(static_cast<double>(agree) / g.labels.size(), 0.85);
    // Gesture frames of the output, by wrist height, follow the label track.
    const motion::Annotation ann = motion::annotate(motion::resample(back, model_->fps));
    std::vector<double> lift, lab;
    for (int t = 0; t < ann.lift.rows() && t < static_cast<int>(g.labels.size()); ++t) {
      lift.push_back(ann.lift(t, 1));
      lab.push_back(g.labels[static_cast<size_t>(t)]);
    }
    EXPECT_GT(pearson(lift, lab), 0.7) << fps;
  }
}

TEST_F(SyntheticModel, EditedLabelsDriveTheMotion) {
  std::vector<int> labels(150, 0);
  for (int t = 40; t < 100; ++t) labels[static_cast<size_t>(t)] = 1;
  model::GenerateOptions opt;
  opt.fps = 15;
  const model::Generated g = model::generate_from_labels(*model_, labels, 0, opt);
  ASSERT_EQ(g.motion.frames(), 150);
  const motion::Annotation ann = motion::annotate(g.motion);
  double in = 0, out = 0;
  for (int t = 50; t < 90; ++t) in += ann.lift(t, 1) / 40;
  for (int t = 0; t < 30; ++t) out += ann.lift(t, 1) / 30;
  EXPECT_GT(in, out + 0.3);  // the arm is up where the artist put a gesture
  // Same seed, same motion.
  EXPECT_EQ(model::generate_from_labels(*model_, labels, 0, opt).motion.channels, g.motion.channels);
  std::vector<int> bad = labels;
  bad[3] = 5;
  EXPECT_THROW(model::generate_from_labels(*model_, bad, 0, opt), std::invalid_argument);
}

TEST_F(SyntheticModel, SaveLoadRoundTripAndProvenance) {
  const std::string path = dir_->file("m.cvb");
  model_->save(path);
  const model::CoverbalModel back = model::CoverbalModel::load(path);
  EXPECT_EQ(back.label_names, model_->label_names);
  EXPECT_EQ(back.pose_joints, model_->pose_joints);
  EXPECT_TRUE(back.has_speech_model);
  EXPECT_EQ(back.segments.segments.size(), model_->segments.segments.size());
  EXPECT_NE(back.provenance_json.find("bvh_sha256"), std::string::npos);
  std::vector<int> labels(60, 1);
  model::GenerateOptions opt;
  EXPECT_EQ(model::generate_from_labels(back, labels, 0, opt).motion.channels,
            model::generate_from_labels(*model_, labels, 0, opt).motion.channels);
}

TEST_F(SyntheticModel, DamagedAndWrongVersionModelsGiveClearErrors) {
  const std::string path = dir_->file("m2.cvb");
  model_->save(path);
  std::string bytes = read_file(path);
  auto expect = [&](const std::string& content, const char* fragment) {
    const std::string p = dir_->file("damaged.cvb");
    write_file_atomically(p, content);
    try {
      model::CoverbalModel::load(p);
      ADD_FAILURE() << "loaded: " << fragment;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("damaged.cvb"), std::string::npos) << e.what();
    }
  };
  expect(bytes.substr(0, bytes.size() / 2), "truncated");
  std::string flipped = bytes;
  flipped[flipped.size() - 100] ^= 1;
  expect(flipped, "corrupted");
  model::Container c = model_->to_container();
  c.metadata["coverbal.format_version"] = "99";
  expect(c.to_bytes(), "format version 99 is not supported");
  model::Container other;
  other.put("x", Eigen::MatrixXd::Zero(1, 1));
  expect(other.to_bytes(), "not a Coverbal model");
  expect("BVH is not a model", "not a model file");
}

TEST_F(SyntheticModel, MotionOnlyRetrainKeepsTheSpeechModel) {
  std::vector<model::TakeSpec> motion_only = {{dir_->file("take1.bvh"), ""}};
  model::TrainOptions o = tiny_options();
  o.keep_speech_from = model_;
  const model::CoverbalModel m = model::train_model(motion_only, o);
  EXPECT_TRUE(m.has_speech_model);
  EXPECT_EQ(m.crf.state_weights, model_->crf.state_weights);
  EXPECT_EQ(m.gpdm.X.rows(), 150);  // one 10 s take at 15 fps
  // And a motion-only model has no speech half.
  model::TrainOptions p = tiny_options();
  const model::CoverbalModel mo = model::train_model(motion_only, p);
  EXPECT_FALSE(mo.has_speech_model);
  audio::FeatureConfig fc;
  EXPECT_THROW(model::predict_labels(mo, audio::compute_features_file(dir_->file("unseen.wav"), fc)), std::invalid_argument);
}

TEST_F(SyntheticModel, GpdmEarlyStoppingOnPosesBetweenFrames) {
  std::vector<model::TakeSpec> motion_only = {{dir_->file("take1.bvh"), ""}};
  model::TrainOptions o = tiny_options();
  o.gpdm.lbfgs.max_iterations = 300;
  o.gpdm_validation_poses = 40;
  std::vector<std::string> lines;
  const model::CoverbalModel m = model::train_model(motion_only, o, [&](const std::string& l) { lines.push_back(l); });
  EXPECT_EQ(m.gpdm.X.rows(), 150);  // the held-out poses are not training frames
  bool announced = false;
  for (const auto& l : lines) announced |= l.find("early stopping on 40 held-out poses") != std::string::npos;
  EXPECT_TRUE(announced);
  const nlohmann::json t = nlohmann::json::parse(m.provenance_json)["timings"];
  std::cout << "gpdm: " << t["gpdm_iterations"] << " iterations, best " << t["gpdm_best_iteration"] << ", held-out rms "
            << t["gpdm_validation_rms"] << "; " << t["gpdm_stop"] << "\n";
  EXPECT_EQ(t["gpdm_validation_poses"].get<int>(), 40);
  EXPECT_LE(t["gpdm_best_iteration"].get<int>(), t["gpdm_iterations"].get<int>());
  EXPECT_TRUE(t["gpdm_early_stopped"].get<bool>());  // the patience rule stopped it
  EXPECT_LT(t["gpdm_iterations"].get<int>(), 300);
  EXPECT_GT(t["gpdm_validation_rms"].get<double>(), 0.0);
  EXPECT_LT(t["gpdm_validation_rms"].get<double>(), 0.05);  // rad: between-frame poses of a smooth take
}

TEST_F(SyntheticModel, GpdmEarlyStoppingNeedsASourceAboveTwiceTheModelRate) {
  const std::string slow = dir_->file("take_20fps.bvh");
  motion::write_bvh(slow, synthetic_take(10.0, 20.0, 0.4));  // 20 fps < 2 x 15 fps
  model::TrainOptions o = tiny_options();
  o.gpdm_validation_poses = 40;
  std::vector<std::string> lines;
  const model::CoverbalModel m = model::train_model({{slow, ""}}, o, [&](const std::string& l) { lines.push_back(l); });
  bool said = false;
  for (const auto& l : lines) said |= l.find("early stopping is off") != std::string::npos;
  EXPECT_TRUE(said);
  const nlohmann::json t = nlohmann::json::parse(m.provenance_json)["timings"];
  EXPECT_FALSE(t.contains("gpdm_early_stopped"));
  EXPECT_EQ(t["gpdm_iterations"].get<int>(), o.gpdm.lbfgs.max_iterations);
}

TEST_F(SyntheticModel, UnreadableAudioNamesTheFile) {
  const std::string bad = dir_->file("not_audio.wav");
  write_file_atomically(bad, "this is not a RIFF file at all");
  audio::FeatureConfig fc;
  try {
    audio::compute_features_file(bad, fc);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not_audio.wav"), std::string::npos) << e.what();
  }
}

TEST_F(SyntheticModel, BeatTimingKeepsLengthAndLabelsAndNeedsTheSpeech) {
  audio::FeatureConfig fc;
  fc.fps = model_->fps;
  const audio::FeatureTrack ft = audio::compute_features_file(dir_->file("unseen.wav"), fc);
  model::GenerateOptions plain;
  model::GenerateOptions timed = plain;
  timed.synthesis.beat_timing = true;
  const model::Generated a = model::generate_from_features(*model_, ft, plain);
  const model::Generated b = model::generate_from_features(*model_, ft, timed);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.motion.frames(), b.motion.frames());
  EXPECT_EQ(a.synthesis.chosen_segments, b.synthesis.chosen_segments);
  double largest_offset = 0;
  for (const auto& p : b.synthesis.pieces) largest_offset = std::max(largest_offset, p.beat_offset);
  EXPECT_GT(largest_offset, 0.0) << "the syllable-rate loudness re-times something";
  EXPECT_LE(largest_offset, timed.synthesis.beat.max_offset_frames);
  EXPECT_NE(a.motion.channels, b.motion.channels);
  // From labels: the same, given the speech; without it, a clear error.
  const model::Generated c = model::generate_from_labels(*model_, a.labels, ft.duration_s, timed, {}, &ft);
  EXPECT_EQ(c.motion.channels, b.motion.channels);
  EXPECT_THROW(model::generate_from_labels(*model_, a.labels, 0, timed), std::invalid_argument);
  // The curves it aligns.
  const Eigen::VectorXd speed = model::training_wrist_speed(*model_);
  ASSERT_EQ(speed.size(), model_->gpdm.X.rows());
  EXPECT_TRUE(speed.allFinite());
  EXPECT_GT(speed.maxCoeff(), 0.1);
  const Eigen::VectorXd drive = model::speech_drive(ft, static_cast<long>(a.labels.size()) + 5);
  ASSERT_EQ(drive.size(), static_cast<Eigen::Index>(a.labels.size()) + 5);
  EXPECT_GE(drive.minCoeff(), drive.maxCoeff() - 40.0 - 1e-9) << "silence is floored 40 dB below the loud frames";
  double loud = 0, quiet = 0;
  int nl = 0, nq = 0;
  for (Eigen::Index t = 0; t < static_cast<Eigen::Index>(a.labels.size()); ++t) {
    const double time = static_cast<double>(t) / model_->fps;
    if (speaking_at(time) && speaking_at(time - 0.3) && speaking_at(time + 0.3)) loud += drive(t), ++nl;
    if (!speaking_at(time) && !speaking_at(time - 0.3) && !speaking_at(time + 0.3)) quiet += drive(t), ++nq;
  }
  EXPECT_GT(loud / nl, quiet / nq + 20.0);
}

TEST_F(SyntheticModel, PoseSettingsAreStoredAndReadBack) {
  // TrainOptions.pose used to be lost: layout() rebuilt it with the default axes, so a model trained with others
  // was read back (and decoded) with Y up and +Z forward.
  model::TrainOptions o = tiny_options();
  o.pose.joints = {"Hips", "RightArm", "RightForeArm", "LeftArm", "LeftForeArm"};
  o.pose.up_axis = 2;
  o.pose.forward_axis = 0;
  const model::CoverbalModel m = model::train_model({{dir_->file("take0.bvh"), dir_->file("take0.wav")}}, o);
  EXPECT_EQ(m.pose_joints, o.pose.joints);
  EXPECT_EQ(m.pose_up_axis, 2);
  EXPECT_EQ(m.pose_forward_axis, 0);
  const std::string path = dir_->file("pose.cvb");
  m.save(path);
  const model::CoverbalModel back = model::CoverbalModel::load(path);
  EXPECT_EQ(back.pose_joints, o.pose.joints);
  EXPECT_EQ(back.layout().up_axis, 2);
  EXPECT_EQ(back.layout().forward_axis, 0);
  EXPECT_EQ(back.layout().joints, m.layout().joints);
  // A model kept for its motion half passes its settings on.
  model::TrainOptions keep = tiny_options();
  keep.keep_motion_from = &back;
  const model::CoverbalModel kept = model::train_model({{dir_->file("take1.bvh"), dir_->file("take1.wav")}}, keep);
  EXPECT_EQ(kept.pose_up_axis, 2);
  EXPECT_EQ(kept.pose_forward_axis, 0);
  // Files written before the axes were stored read with the defaults.
  model::Container c = m.to_container();
  c.metadata.erase("pose_axes");
  const model::CoverbalModel old = model::CoverbalModel::from_container(model::Container::from_bytes(c.to_bytes(), "old.cvb"));
  EXPECT_EQ(old.pose_up_axis, 1);
  EXPECT_EQ(old.pose_forward_axis, 2);
}

TEST_F(SyntheticModel, ActivitySchemeTrainsThreeLabelsAndRoundTrips) {
  model::TrainOptions o = tiny_options();
  o.annotation.scheme = motion::AnnotationScheme::kActivity;
  const model::CoverbalModel m =
      model::train_model({{dir_->file("take0.bvh"), dir_->file("take0.wav")}, {dir_->file("take1.bvh"), dir_->file("take1.wav")}}, o);
  EXPECT_EQ(m.label_names, (std::vector<std::string>{"rest", "low activity", "high activity"}));
  EXPECT_EQ(m.crf.label_names, m.label_names);
  std::vector<int> count(3, 0);
  for (const auto& seg : m.segments.segments) count[static_cast<size_t>(seg.label)] += seg.length;
  for (int k = 0; k < 3; ++k) EXPECT_GT(count[static_cast<size_t>(k)], 0) << "label " << k << " has training frames";
  const std::string path = dir_->file("activity.cvb");
  m.save(path);
  const model::CoverbalModel back = model::CoverbalModel::load(path);
  EXPECT_EQ(back.annotation.scheme, motion::AnnotationScheme::kActivity);
  EXPECT_EQ(back.annotation.activity.speed_thresholds, m.annotation.activity.speed_thresholds);
  EXPECT_EQ(back.label_names, m.label_names);
  audio::FeatureConfig fc;
  fc.fps = m.fps;
  const model::Generated g = model::generate_from_features(back, audio::compute_features_file(dir_->file("unseen.wav"), fc), {});
  for (int l : g.labels) EXPECT_TRUE(l >= 0 && l < 3);
  EXPECT_EQ(g.marginals.cols(), 3);
  // A model written before the scheme existed (no "scheme" key) reads as the paper's wrist-height model.
  model::Container c = model_->to_container();
  c.metadata["annotation"] = R"({"threshold":0.25,"left_wrist":"","right_wrist":"","up_axis":1})";
  EXPECT_EQ(model::CoverbalModel::from_container(model::Container::from_bytes(c.to_bytes(), "old.cvb")).annotation.scheme,
            motion::AnnotationScheme::kWristHeight);
  // Label names that do not fit the scheme are a clear error.
  model::Container bad = m.to_container();
  bad.metadata["label_names"] = R"(["rest","active"])";
  try {
    model::CoverbalModel::from_container(model::Container::from_bytes(bad.to_bytes(), "bad.cvb"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.cvb"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("3 labels"), std::string::npos) << e.what();
  }
}

TEST(ModelRealData, TwentySecondExcerptTrainsAndGenerates) {
  COVERBAL_REQUIRE_SHARED(bvh, "zeggs/001_Neutral_0.bvh");
  COVERBAL_REQUIRE_SHARED(wav, "zeggs/001_Neutral_0.wav");
  TempDir dir;
  motion::Motion m = motion::read_bvh(bvh);
  // 20 s from 30 s on (speech with gestures and rests).
  const int start = 30 * 60, frames = 20 * 60;
  m.channels = m.channels.middleRows(start, frames).eval();
  motion::write_bvh(dir.file("excerpt.bvh"), m);
  SF_INFO info{};
  SNDFILE* in = sf_open(wav.c_str(), SFM_READ, &info);
  ASSERT_NE(in, nullptr);
  sf_seek(in, 30 * info.samplerate, SEEK_SET);
  std::vector<float> x(static_cast<size_t>(20 * info.samplerate));
  sf_readf_float(in, x.data(), static_cast<sf_count_t>(x.size()));
  sf_close(in);
  write_wav(dir.file("excerpt.wav"), x, info.samplerate);
  model::TrainOptions o = tiny_options();
  o.gpdm.latent_dim = 5;
  const model::CoverbalModel model = model::train_model({{dir.file("excerpt.bvh"), dir.file("excerpt.wav")}}, o);
  audio::FeatureConfig fc;
  fc.fps = model.fps;
  const audio::FeatureTrack ft = audio::compute_features_file(dir.file("excerpt.wav"), fc);
  model::GenerateOptions g;
  g.fps = 30;
  const model::Generated out = model::generate_from_features(model, ft, g);
  EXPECT_NEAR(out.motion.frames(), 600, 1);
  const motion::WorldPose w = motion::forward_kinematics(out.motion.skeleton, motion::decode(out.motion));
  const int rh = out.motion.skeleton.find("RightHand");
  double lo = 1e9, hi = -1e9;
  for (int f = 0; f < w.frames; ++f) lo = std::min(lo, w.position(f, rh).y()), hi = std::max(hi, w.position(f, rh).y());
  EXPECT_GT(hi - lo, 5.0);  // centimetres: the hand moves
}

TEST_F(SyntheticModel, AugmentedCopiesJoinTheSpeechTrainingWithTheTakesLabels) {
  model::TrainOptions o = tiny_options();
  o.augment = audio::AugmentConfig::parse("white:10,room:0.5,speed:1.1");
  const std::vector<model::TakeSpec> takes = {{dir_->file("take0.bvh"), dir_->file("take0.wav")},
                                              {dir_->file("take1.bvh"), dir_->file("take1.wav")}};
  model::CoverbalModel base;
  base.fps = o.fps;
  base.annotation = o.annotation;
  base.crf_input = o.crf_input;
  std::vector<std::string> lines;
  const model::TrainingData data = model::read_takes(takes, o, base, [&](const std::string& l) { lines.push_back(l); });
  ASSERT_EQ(data.crf_inputs.size(), 8u);  // per take: the clean speech, then its three copies
  EXPECT_EQ(data.augmented_sequences, 6);
  for (size_t take = 0; take < 2; ++take) {
    const Eigen::MatrixXd& clean = data.crf_inputs[4 * take];
    for (size_t c = 1; c <= 3; ++c) {
      const Eigen::MatrixXd& copy = data.crf_inputs[4 * take + c];
      // The same frames (a speed copy's features are taken at fps * factor) with the take's labels...
      EXPECT_LE(std::abs(copy.rows() - clean.rows()), 1) << take << " " << c;
      EXPECT_EQ(data.crf_labels[4 * take + c],
                std::vector<int>(data.crf_labels[4 * take].begin(), data.crf_labels[4 * take].begin() + copy.rows()));
      // ...and different features.
      EXPECT_GT((copy - clean.topRows(copy.rows())).cwiseAbs().maxCoeff(), 0.1) << take << " " << c;
    }
  }
  bool said = false;
  for (const auto& l : lines) said |= l.find("also seen as white:10,room:0.5,speed:1.1") != std::string::npos;
  EXPECT_TRUE(said);
  // Deterministic for a seed, different for another.
  const model::TrainingData again = model::read_takes(takes, o, base);
  EXPECT_TRUE(again.crf_inputs[1].isApprox(data.crf_inputs[1]));
  o.augment.seed = 5;
  const model::TrainingData other = model::read_takes(takes, o, base);
  EXPECT_FALSE(other.crf_inputs[1].isApprox(data.crf_inputs[1]));
  // The model records what it heard.
  o.crf.lbfgs.max_iterations = 5;
  const model::CoverbalModel m = model::train_model(takes, o);
  const nlohmann::json prov = nlohmann::json::parse(m.provenance_json);
  EXPECT_EQ(prov["augment"]["copies"], "white:10,room:0.5,speed:1.1");
  EXPECT_EQ(prov["augment"]["seed"], 5);
}

TEST_F(SyntheticModel, TheModelKeepsItsFeatureSettingsAndGenerationUsesThem) {
  model::CoverbalModel m = *model_;
  m.features.activity_range_db = 12.5;  // a setting nobody uses, to see it travel
  m.features.pitch.max_hz = 420;
  const std::string path = dir_->file("features.cvb");
  m.save(path);
  const model::CoverbalModel back = model::CoverbalModel::load(path);
  EXPECT_EQ(back.features.activity_range_db, 12.5);
  EXPECT_EQ(back.features.pitch.max_hz, 420);
  EXPECT_EQ(model::speech_features(back, dir_->file("unseen.wav")).speaking,
            [&] {
              audio::FeatureConfig fc = back.features;
              fc.fps = back.fps;
              return audio::compute_features_file(dir_->file("unseen.wav"), fc).speaking;
            }());
  // A file written before the settings were stored reads the settings of those versions.
  model::Container c = m.to_container();
  c.metadata.erase("speech.features");
  const model::CoverbalModel old = model::CoverbalModel::from_container(c);
  EXPECT_EQ(old.features.activity_range_db, model::legacy_features().activity_range_db);
  EXPECT_EQ(old.features.gap_fill_s, model::legacy_features().gap_fill_s);
  // Settings the file lacks keep those values; a wrong type is refused naming the file.
  c.metadata["speech.features"] = R"({"hangover_s": 0.2})";
  EXPECT_EQ(model::CoverbalModel::from_container(c).features.hangover_s, 0.2);
  EXPECT_EQ(model::CoverbalModel::from_container(c).features.activity_range_db, model::legacy_features().activity_range_db);
  c.metadata["speech.features"] = R"({"hangover_s": "long"})";
  EXPECT_THROW(model::CoverbalModel::from_container(c), InputError);
  // Training records the options' settings; keeping a speech half keeps its settings.
  model::TrainOptions o = tiny_options();
  o.features.hangover_s = 0.21;
  o.augment = audio::AugmentConfig();
  o.crf.lbfgs.max_iterations = 5;
  const model::CoverbalModel trained = model::train_model({{dir_->file("take0.bvh"), dir_->file("take0.wav")}}, o);
  EXPECT_EQ(trained.features.hangover_s, 0.21);
  EXPECT_EQ(trained.features.fps, trained.fps);
  o.keep_speech_from = &back;
  const model::CoverbalModel kept = model::train_model({{dir_->file("take0.bvh"), ""}}, o);
  EXPECT_EQ(kept.features.activity_range_db, 12.5);
  EXPECT_NE(kept.features.hangover_s, 0.21);
  EXPECT_EQ(model_->features.hangover_s, audio::FeatureConfig().hangover_s);
}

TEST_F(SyntheticModel, CancellingWhileAugmentingStopsTheTraining) {
  model::TrainOptions o = tiny_options();
  o.augment = audio::AugmentConfig::standard();
  std::vector<std::string> stages;
  const Progress p([&](double, const std::string& stage) {
    stages.push_back(stage);
    return stage.find("augmenting") == std::string::npos || stages.size() < 40;  // let a few updates through
  });
  EXPECT_THROW(model::train_model({{dir_->file("take0.bvh"), dir_->file("take0.wav")}}, o, {}, p), Cancelled);
  bool augmenting = false;
  for (const auto& s : stages) augmenting |= s.find("augmenting") != std::string::npos;
  EXPECT_TRUE(augmenting);
}

TEST_F(SyntheticModel, CaptureDecodingPlaysTheStoredTrainingPosesAndOldModelsFallBackToTheGpMean) {
  ASSERT_EQ(model_->training_poses.rows(), model_->gpdm.X.rows());
  ASSERT_EQ(model_->training_poses.cols(), model_->gpdm.pose_dim());
  const std::string path = dir_->file("poses.cvb");
  model_->save(path);
  const model::CoverbalModel back = model::CoverbalModel::load(path);
  EXPECT_EQ(back.training_poses, model_->training_poses);  // bit for bit

  std::vector<int> labels(90, 0);
  for (int t = 30; t < 70; ++t) labels[static_cast<size_t>(t)] = 1;
  model::GenerateOptions opt;
  opt.fps = model_->fps;  // the model rate: output frame t is synthesis frame t
  const model::Generated g = model::generate_from_labels(back, labels, 0, opt);
  EXPECT_EQ(g.decoding, synth::Decoding::kCapture);
  EXPECT_TRUE(g.warnings.empty());
  const Eigen::MatrixXd Y = motion::to_pose_vectors(g.motion.skeleton, motion::decode(g.motion), back.layout());
  int whole_rows = 0;
  for (Eigen::Index t = 0; t < g.synthesis.source.size(); ++t) {
    const double s = g.synthesis.source(t);
    if (!std::isfinite(s) || std::abs(s - std::round(s)) > 1e-9) continue;
    ++whole_rows;  // a frame playing a whole training row is that captured pose (to the BVH's rounding)
    EXPECT_LT((Y.row(t) - back.training_poses.row(static_cast<Eigen::Index>(std::round(s)))).cwiseAbs().maxCoeff(), 1e-6)
        << "frame " << t;
  }
  EXPECT_GT(whole_rows, 5);  // most pieces are time-warped to their runs; some frames still land on whole rows

  model::CoverbalModel old = back;  // as a model file written before the poses were stored
  old.training_poses.resize(0, 0);
  old.save(dir_->file("old.cvb"));
  const model::Generated o = model::generate_from_labels(model::CoverbalModel::load(dir_->file("old.cvb")), labels, 0, opt);
  EXPECT_EQ(o.decoding, synth::Decoding::kGpMean);
  ASSERT_EQ(o.warnings.size(), 1u);
  EXPECT_NE(o.warnings[0].find("GP mean"), std::string::npos);
  opt.decoding = synth::Decoding::kGpMean;
  EXPECT_EQ(o.motion.channels, model::generate_from_labels(back, labels, 0, opt).motion.channels);
  EXPECT_NE(o.motion.channels, g.motion.channels);

  model::CoverbalModel bad = back;  // poses of the wrong shape are refused by name
  bad.training_poses.conservativeResize(bad.training_poses.rows() - 1, Eigen::NoChange);
  bad.save(dir_->file("bad.cvb"));
  try {
    model::CoverbalModel::load(dir_->file("bad.cvb"));
    FAIL() << "a model with mis-shaped training poses loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("training poses"), std::string::npos) << e.what();
  }
}
