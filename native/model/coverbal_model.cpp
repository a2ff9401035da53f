// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/coverbal_model.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "model/json_value.h"
#include "crf/serialize.h"
#include "model/json_io.h"
#include "motion/bvh.h"

namespace coverbal::model {
namespace {

using json = nlohmann::json;

std::map<std::string, Eigen::MatrixXd> prefixed(const Container& c, const std::string& prefix) {
  std::map<std::string, Eigen::MatrixXd> out;
  for (const auto& [name, t] : c.tensors)
    if (name.rfind(prefix, 0) == 0 && t.dtype == "F64") out[name] = c.matrix(name);
  return out;
}

json parse_meta_json(const Container& c, const std::string& key) {
  try {
    return json::parse(c.meta(key));
  } catch (const json::exception& e) {
    throw InputError(c.source(), "metadata '" + key + "' is not valid JSON (" + e.what() + ")");
  }
}

}  // namespace

namespace {
constexpr CrfInput kCrfInputs[] = {CrfInput::kRelativeAndSpeaking, CrfInput::kValuesAndSpeaking, CrfInput::kValues,
                                   CrfInput::kNormalizedAndSpeaking, CrfInput::kNormalized};
}  // namespace

const char* crf_input_name(CrfInput input) {
  switch (input) {
    case CrfInput::kNormalized: return "normalized";
    case CrfInput::kValues: return "values";
    case CrfInput::kValuesAndSpeaking: return "values+speaking";
    case CrfInput::kNormalizedAndSpeaking: return "normalized+speaking";
    case CrfInput::kRelativeAndSpeaking: return "relative+speaking";
  }
  return "?";
}

std::string crf_input_names(const char* separator) {
  std::string out;
  for (CrfInput c : kCrfInputs) out += (out.empty() ? "" : separator) + std::string(crf_input_name(c));
  return out;
}

CrfInput parse_crf_input(const std::string& name) {
  for (CrfInput c : kCrfInputs)
    if (name == crf_input_name(c)) return c;
  throw std::invalid_argument("unknown CRF input '" + name + "' (" + crf_input_names() + ")");
}

Eigen::MatrixXd crf_input_matrix(const audio::FeatureTrack& features, CrfInput input) {
  switch (input) {
    case CrfInput::kNormalized: return features.normalized;
    case CrfInput::kValues: return features.values;
    case CrfInput::kRelativeAndSpeaking: {
      using FT = audio::FeatureTrack;
      Eigen::MatrixXd x(features.values.rows(), features.values.cols() + 1);
      x.leftCols(features.values.cols()) = features.values;
      std::vector<double> f0, energy;
      for (Eigen::Index t = 0; t < x.rows(); ++t) {
        if (!features.speaking[static_cast<size_t>(t)]) continue;
        energy.push_back(x(t, FT::kEnergy));
        if (x(t, FT::kF0) > 0) f0.push_back(std::log2(x(t, FT::kF0)));
      }
      auto median = [](std::vector<double>& v) {
        if (v.empty()) return 0.0;
        std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
        return v[v.size() / 2];
      };
      const double f0_ref = median(f0), energy_ref = median(energy);
      for (Eigen::Index t = 0; t < x.rows(); ++t) {
        const bool speaking = features.speaking[static_cast<size_t>(t)] != 0;
        if (x(t, FT::kF0) > 0) x(t, FT::kF0) = 12.0 * (std::log2(x(t, FT::kF0)) - f0_ref);
        if (speaking) x(t, FT::kEnergy) -= energy_ref;
        x(t, x.cols() - 1) = speaking ? 1.0 : 0.0;
      }
      return x;
    }
    case CrfInput::kValuesAndSpeaking:
    case CrfInput::kNormalizedAndSpeaking: {
      const Eigen::MatrixXd& base = input == CrfInput::kValuesAndSpeaking ? features.values : features.normalized;
      Eigen::MatrixXd x(base.rows(), base.cols() + 1);
      x.leftCols(base.cols()) = base;
      for (Eigen::Index t = 0; t < x.rows(); ++t) x(t, x.cols() - 1) = features.speaking[static_cast<size_t>(t)] ? 1.0 : 0.0;
      return x;
    }
  }
  throw std::invalid_argument("crf_input_matrix: bad input kind");
}

audio::FeatureConfig legacy_features() {
  audio::FeatureConfig f;  // the defaults of those versions, where they have changed since:
  f.activity_range_db = 50;
  f.gap_fill_s = 0.3;
  return f;
}

motion::PoseLayout CoverbalModel::layout() const {
  motion::PoseVectorConfig cfg;
  cfg.joints = pose_joints;
  cfg.up_axis = pose_up_axis;
  cfg.forward_axis = pose_forward_axis;
  return motion::make_pose_layout(base.skeleton, cfg, "model");
}

Container CoverbalModel::to_container() const {
  Container c;
  c.metadata["coverbal.format"] = "coverbal-model";
  c.metadata["coverbal.format_version"] = std::to_string(kModelFormatVersion);
  c.metadata["coverbal.tool_version"] = COVERBAL_VERSION;
  c.metadata["skeleton.bvh"] = motion::format_bvh(base, 9);
  c.metadata["pose_joints"] = json(pose_joints).dump();
  c.metadata["pose_axes"] = json{{"up", pose_up_axis}, {"forward", pose_forward_axis}}.dump();
  c.metadata["fps"] = json(fps).dump();
  c.metadata["annotation"] = annotation_json(annotation).dump();
  c.metadata["label_names"] = json(label_names).dump();
  c.metadata["provenance"] = provenance_json;
  c.metadata["speech.present"] = has_speech_model ? "true" : "false";
  c.metadata["speech.input"] = crf_input_name(crf_input);
  c.metadata["speech.features"] = feature_config_json(features).dump();
  for (const auto& [k, v] : gpdm.arrays()) c.put(k, v);  // keys are prefixed "gpdm."
  for (const auto& [k, v] : forward.arrays("forward.")) c.put(k, v);
  for (const auto& [k, v] : backward.arrays("backward.")) c.put(k, v);
  std::vector<int> sl, ss, sst, sln;
  for (const auto& s : segments.segments) {
    sl.push_back(s.label);
    ss.push_back(s.sequence);
    sst.push_back(s.start);
    sln.push_back(s.length);
  }
  c.put("segments.label", sl);
  c.put("segments.sequence", ss);
  c.put("segments.start", sst);
  c.put("segments.length", sln);
  c.put("frames.label", frame_labels);
  c.put("frames.sequence", frame_sequence);
  if (training_poses.size() > 0) c.put("frames.poses", training_poses);
  if (has_speech_model) {
    const crf::CrfArrays ca = crf::to_arrays(crf);
    for (const auto& [k, v] : ca.arrays) c.put("crf." + k, v);
    c.metadata["crf.config"] = ca.config_json;
  }
  return c;
}

CoverbalModel CoverbalModel::from_container(const Container& c) {
  const std::string& src = c.source();
  auto fmt = c.metadata.find("coverbal.format");
  if (fmt == c.metadata.end() || fmt->second != "coverbal-model")
    throw InputError(src, "not a Coverbal model (a safetensors file without coverbal.format = coverbal-model)");
  const std::string& ver = c.meta("coverbal.format_version");
  if (ver != std::to_string(kModelFormatVersion))
    throw InputError(src, "model format version " + ver + " is not supported by this Coverbal (" COVERBAL_VERSION
                              ", reads version " + std::to_string(kModelFormatVersion) + "); retrain the model or update Coverbal");
  CoverbalModel m;
  try {
    m.base = motion::parse_bvh(c.meta("skeleton.bvh"), src + " (skeleton)");
    if (m.base.frames() != 1) throw InputError(src, "skeleton must hold exactly one base frame");
    m.pose_joints = json_value<std::vector<std::string>>(parse_meta_json(c, "pose_joints"));
    if (c.metadata.count("pose_axes")) {  // files written before it was stored used the defaults (Y up, +Z)
      const json axes = parse_meta_json(c, "pose_axes");
      m.pose_up_axis = json_value<int>(axes, "up");
      m.pose_forward_axis = json_value<int>(axes, "forward");
    }
    m.fps = json_value<double>(parse_meta_json(c, "fps"));
    m.annotation = parse_annotation_json(parse_meta_json(c, "annotation"));
    m.label_names = json_value<std::vector<std::string>>(parse_meta_json(c, "label_names"));
    if (static_cast<int>(m.label_names.size()) != m.annotation.label_count())
      throw InputError(src, "the model has " + std::to_string(m.label_names.size()) + " label names but its " +
                                motion::annotation_scheme_name(m.annotation.scheme) + " annotation has " +
                                std::to_string(m.annotation.label_count()) + " labels");
  } catch (const std::invalid_argument& e) {
    throw InputError(src, std::string("model annotation settings are invalid (") + e.what() + ")");
  } catch (const json::exception& e) {
    throw InputError(src, std::string("model metadata is inconsistent (") + e.what() + ")");
  }
  m.provenance_json = c.meta("provenance");
  m.has_speech_model = c.meta("speech.present") == "true";
  try {
    m.crf_input = parse_crf_input(c.meta("speech.input"));
  } catch (const std::invalid_argument& e) {
    throw InputError(src, e.what());
  }
  m.features = legacy_features();
  if (c.metadata.count("speech.features")) {
    try {
      m.features = parse_feature_config_json(json::parse(c.meta("speech.features")), m.features);
    } catch (const json::exception& e) {
      throw InputError(src, std::string("model speech feature settings are invalid (") + e.what() + ")");
    }
  }
  try {
    m.gpdm = gp::GpdmModel::from_arrays(prefixed(c, "gpdm."));
    m.forward = gp::SecondOrderPredictor::from_arrays(prefixed(c, "forward."), "forward.");
    m.backward = gp::SecondOrderPredictor::from_arrays(prefixed(c, "backward."), "backward.");
  } catch (const std::invalid_argument& e) {
    throw InputError(src, std::string("motion model is inconsistent: ") + e.what());
  }
  const auto sl = c.ints("segments.label"), ss = c.ints("segments.sequence"), sst = c.ints("segments.start"),
             sln = c.ints("segments.length");
  if (ss.size() != sl.size() || sst.size() != sl.size() || sln.size() != sl.size())
    throw InputError(src, "segment table arrays differ in length");
  m.segments.latent = m.gpdm.X;
  for (size_t i = 0; i < sl.size(); ++i) m.segments.segments.push_back({sl[i], ss[i], sst[i], sln[i]});
  try {
    m.segments.check();
  } catch (const std::invalid_argument& e) {
    throw InputError(src, std::string("segment table is inconsistent: ") + e.what());
  }
  m.frame_labels = c.ints("frames.label");
  m.frame_sequence = c.ints("frames.sequence");
  if (c.has("frames.poses")) {
    m.training_poses = c.matrix("frames.poses");
    if (m.training_poses.rows() != m.gpdm.X.rows() || m.training_poses.cols() != m.gpdm.pose_dim())
      throw InputError(src, "training poses are " + std::to_string(m.training_poses.rows()) + "x" +
                                std::to_string(m.training_poses.cols()) + " for " + std::to_string(m.gpdm.X.rows()) +
                                " frames of " + std::to_string(m.gpdm.pose_dim()) + " pose values");
    if (!m.training_poses.allFinite()) throw InputError(src, "training poses are not finite");
  }
  const int K = static_cast<int>(m.label_names.size());
  for (const auto& s : m.segments.segments)
    if (s.label < 0 || s.label >= K) throw InputError(src, "segment label outside the model's labels");
  const motion::PoseLayout layout = m.layout();
  if (layout.dimension() != m.gpdm.pose_dim())
    throw InputError(src, "pose dimension of the GPDM (" + std::to_string(m.gpdm.pose_dim()) + ") does not match the skeleton (" +
                              std::to_string(layout.dimension()) + ")");
  if (m.has_speech_model) {
    crf::CrfArrays ca;
    for (const auto& [name, t] : c.tensors)
      if (name.rfind("crf.", 0) == 0) ca.arrays[name.substr(4)] = c.matrix(name);
    ca.config_json = c.meta("crf.config");
    m.crf = crf::from_arrays(ca, src);
    if (m.crf.label_names != m.label_names) throw InputError(src, "CRF labels differ from the motion model's labels");
  }
  return m;
}

void CoverbalModel::save(const std::string& path) const { to_container().save(path); }

CoverbalModel CoverbalModel::load(const std::string& path) { return from_container(Container::load(path)); }

}  // namespace coverbal::model
